"""The report's tremor section: a table per subject and a spectrum figure."""

from __future__ import annotations

import json

from pipeline.tremor.identify import identify
from pipeline.tremor.section import tremor_section
from pipeline.tremor.wrist import wrist_document
from tests.tremor.test_identify import BODY, CFG, recording
from tests.tremor.test_wrist import swing, wrist


def test_section_has_a_table_and_a_figure_per_subject(tmp_path):
    docs = {"p1": identify([recording("r", 8.0, {3: 2.0})], BODY, CFG),
            "calm": identify([recording("r", 8.0, {})], BODY, CFG)}  # fmt: skip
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


def _wrist_doc(name: str, gyr_deg_s) -> dict:
    return wrist_document(name, [wrist(16.0, gyr_deg_s, name="rest_1"), wrist(12.0, gyr_deg_s, name="posture", seed=1)],
                          CFG, {"id": "w", "segment": "wrist"})


def test_a_wrist_subject_has_a_table_per_recording_and_its_spectrum(tmp_path):
    docs = {"w1": _wrist_doc("w1", swing(5.0, 60.0, depth=0.3)), "w0": _wrist_doc("w0", swing(10.0, 1.0))}
    paths = []
    for name, doc in docs.items():
        paths.append(tmp_path / f"{name}.json")
        paths[-1].write_text(json.dumps(doc))
    text, figures = tremor_section(paths, tmp_path / "reports")
    a = docs["w1"]["amplitude_deg_s"]["mean"]
    assert 55.0 < a < 62.0  # 60 deg/s, modulated
    assert f"### w1: tremor at 5.00 Hz, {a:.1f} deg/s ({docs['w1']['amplitude_deg']['mean']:.2f}°) at the wrist" in text
    assert "### w0: no tremor found" in text
    assert "| rest_1 | tremor | 4 / 4 / 4 | 5.00 |" in text and "| posture | tremor | 3 / 3 / 3 | 5.00 |" in text
    assert f"| **all** | tremor | 7 / 7 / 7 | 5.00 | {a:.1f} (" in text and "at 0.25 Hz | 100 % |" in text
    assert "| **all** | no tremor found: amplitude 0.02 deg < 0.4 deg" in text
    assert text.count("| **all** |") == 2
    assert [f.name for f in figures] == ["tremor_w0_wrist.png", "tremor_w1_wrist.png"]
    assert all(f.stat().st_size > 10_000 for f in figures)
    assert "![w1 wrist tremor spectrum](tremor_w1_wrist.png)" in text


def test_a_subject_with_both_paths_shows_both(tmp_path):
    doc = {"subject": "both", "source": "truth", **identify([recording("r", 8.0, {3: 2.0})], BODY, CFG),
           "wrist": _wrist_doc("both", swing(5.7, 60.0))}
    (tmp_path / "both.json").write_text(json.dumps(doc))
    text, figures = tremor_section([tmp_path / "both.json"], tmp_path / "reports")
    assert "### both: tremor at 5.70 Hz on EFE 2.01°" in text and "#### both, wrist sensor: tremor at 5.70 Hz" in text
    assert [f.name for f in figures] == ["tremor_both.png", "tremor_both_wrist.png"]
