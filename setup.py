"""Builds the one compiled part of sadrl, the surrogate tree builder (``sadrl/_ctree.c``).

It is the extension module ``sadrl._ctree`` (``sadrl/_ctree_module.c`` is its Python
interface; ``sadrl.compiled_tree`` loads it). ``optional=True``:
where it cannot be compiled, sadrl installs without it and grows the same trees with
scikit-learn's builder, more slowly. ``-ffp-contract=off`` keeps every floating-point
operation as written, so the sums match scikit-learn's bit for bit.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "sadrl._ctree",
            sources=["sadrl/_ctree.c", "sadrl/_ctree_module.c"],
            depends=["sadrl/_ctree.h"],
            extra_compile_args=["-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math"],
            libraries=["m"],
            optional=True,
        )
    ]
)
