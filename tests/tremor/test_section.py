"""The report's tremor section: a table per subject and a spectrum figure."""

from __future__ import annotations

import json

from pipeline.tremor.identify import TremorIdentificationConfig, identify
from pipeline.tremor.section import tremor_section
from tests.tremor.test_identify import BODY, recording


def test_section_has_a_table_and_a_figure_per_subject(tmp_path):
    docs = {"p1": identify([recording("r", 8.0, {3: 2.0})], BODY, TremorIdentificationConfig()),
            "calm": identify([recording("r", 8.0, {})], BODY, TremorIdentificationConfig())}  # fmt: skip
    paths = []
    for name, doc in docs.items():
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps({"subject": name, "source": "truth", **doc}))
    text, figures = tremor_section(paths, tmp_path / "reports")
    assert "### p1: tremor at 5.70 Hz on EFE 2.01°" in text
    assert "### calm: no tremor found" in text
    assert text.count("| SFE |") == 2 and "no tremor found: amplitude" in text
    assert [f.name for f in figures] == ["tremor_calm.png", "tremor_p1.png"]
    assert all(f.stat().st_size > 10_000 for f in figures)
    assert "![p1 tremor spectrum](tremor_p1.png)" in text


def test_no_documents_no_section(tmp_path):
    assert tremor_section([], tmp_path) == ("", [])
