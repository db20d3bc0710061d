"""Maintenance: ``python -m pysim.scenario --write-builtins [--keep-control]`` rewrites the built-in files."""
import sys

from .builtins import write_builtins

if "--write-builtins" not in sys.argv:
    sys.exit("usage: python -m pysim.scenario --write-builtins [--keep-control]")
for p in write_builtins(control_defaults="--keep-control" not in sys.argv):
    print(p)
