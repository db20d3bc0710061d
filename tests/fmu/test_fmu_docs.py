"""docs/fmus.md is the variable table of the installed FMUs (regenerate with `python -m pysim.fmu_docs`)."""
from pathlib import Path

from pysim import fmu_docs


def test_fmu_tables_in_docs_are_current():
    doc = Path(__file__).resolve().parents[2] / "docs" / "fmus.md"
    assert doc.read_text() == fmu_docs.markdown(), "docs/fmus.md is stale: run python -m pysim.fmu_docs > docs/fmus.md"
