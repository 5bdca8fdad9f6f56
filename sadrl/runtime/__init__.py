"""Where and how runs execute, and what they leave behind: executors (local processes,
Slurm, Ray; :mod:`.executors`, :mod:`.slurm`, :mod:`.ray`), sweeps (:mod:`.sweep`),
common-seed evaluation (:mod:`.evaluation`), atomic storage and run claims
(:mod:`.storage`), a run folder's files (:mod:`.layout`) and provenance
(:mod:`.provenance`). Import the modules themselves: this package loads nothing."""
