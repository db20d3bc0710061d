"""``python -m pysim.control``: the margins table of every loop (docs/control.md)."""
from .design import margins_report

print(margins_report())
