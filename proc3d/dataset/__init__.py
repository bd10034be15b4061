"""`pcgc dataset build`: the Proc3D paper's data pipeline, as stages over a content-addressed store.

    source -> validate -> render -> caption -> instruct -> split -> export

Each stage is a plain function over picklable work units (stages.py), so the same code runs in a
local process pool or on Ray (engines.py); the driver (pipeline.py) alone reads and writes the
store (store.py), assembles outputs in a fixed order and writes every file whole. docs/dataset.md
is the user's guide.
"""
