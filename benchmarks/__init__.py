"""Naive reference pipelines and envs that ``sadrl bench`` measures sadrl against."""
