"""``python -m pysim.control.analysis``: the margins table of every loop (docs/control.md)."""
from .report import margins_report

print(margins_report())
