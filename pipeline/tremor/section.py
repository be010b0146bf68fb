"""The report's tremor section: per subject, the identified tremor (a table) and its spectrum (a
figure), and where it was evaluated, the controller trained on it against the generic-trained one.

``tremor_section(paths, out_dir, evaluations)`` reads the tremor stage's documents
(``processed/tremor/<subject>.json``, docs/tremor.md) and returns the section's markdown and the
figures it wrote. A joint-path document (``tremor/1``) gives a table per joint and
``<out_dir>/tremor_<subject>.png`` (PSD per joint on a log scale, the tremor band shaded, the
dominant frequency marked); a wrist-path document (``tremor-wrist/1``, on its own or under a
joint document's ``wrist`` key) a table per recording and for the subject (frequency, amplitude in
deg/s and deg, harmonic, modulation, windows with tremor and at rest, the share of the at-rest
windows with tremor) and ``<out_dir>/tremor_<subject>_wrist.png`` (the summed-axis gyro PSD of
the windows described and of all windows). Image links are relative to ``out_dir``, where the
report's markdown is written. ``evaluations`` (case → ``evaluation/<case>/summary.json``) add,
per subject, every case evaluated on its tremor with both ``td7`` and ``td7_generic``: IQM [95 %
CI] over seeds × paired episodes and the probability that the patient-trained controller does
better (``comparison_table``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable, Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.tremor.wrist import SCHEMA as WRIST_SCHEMA  # noqa: E402


def _fmt(v: float | None, digits: int = 2) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def subject_table(doc: dict) -> list[str]:
    """Markdown rows: one per joint of one subject's tremor document."""
    lines = [
        "| joint | tremor | dominant Hz | harmonic Hz (ratio) | amplitude ° (p10–p90) | torque N·m (peak) |",
        "|---|---|---|---|---|---|",
    ]
    for joint, e in doc["joints"].items():
        status = "yes" if e["tremor"] else e["status"]
        harmonic = f"{_fmt(e['harmonic_hz'])} ({_fmt(e['harmonic_ratio'])})" if e["harmonic_hz"] is not None else "–"
        lines.append(
            f"| {joint} | {status} | {_fmt(e['dominant_hz'])} | {harmonic} | "
            f"{_fmt(e['amplitude_deg'])} ({_fmt(e['amplitude_p10_deg'])}–{_fmt(e['amplitude_p90_deg'])}) | "
            f"{_fmt(e['torque_amplitude_nm'])} ({_fmt(e['torque_peak_nm'])}) |"
        )
    return lines


def spectrum_figure(doc: dict, path: Path) -> Path:
    """The subject's PSD per joint (deg²/Hz, log scale) with the band and the found peaks; PNG at ``path``."""
    f = np.asarray(doc["spectrum"]["frequency_hz"])

    def draw(ax) -> None:
        for joint, psd in doc["spectrum"]["psd_deg2_per_hz"].items():
            e = doc["joints"][joint]
            style = "-" if e["tremor"] else ":"
            ax.semilogy(f, np.maximum(np.asarray(psd), 1e-12), style, lw=1.4 if e["tremor"] else 1.0,
                        label=joint + (" (tremor)" if e["tremor"] else ""))  # fmt: skip
        _band_and_peak(ax, doc["band_hz"], doc.get("dominant_hz"))
        ax.set_xlabel("frequency, Hz")
        ax.set_ylabel("joint angle PSD, deg²/Hz")
        ax.set_title(f"{doc['subject']}: joint-angle spectrum (mean over {len(doc['recordings'])} recordings)", fontsize=10)
        ax.legend(fontsize=7, ncol=2, loc="upper right")

    return _plot(path, draw)


def _wrist_row(label: str, e: dict) -> str:
    a, d = e["amplitude_deg_s"], e["amplitude_deg"]
    harmonic = f"{_fmt(e['harmonic_hz'])} ({_fmt(e['harmonic_ratio_rate'])})" if e.get("harmonic_hz") is not None else "–"
    modulation = f"{_fmt(e['modulation_depth'])}" + (f" at {_fmt(e['modulation_hz'])} Hz" if e.get("modulation_hz") is not None else "")
    share = "–" if e.get("rest_tremor_share") is None else f"{100 * e['rest_tremor_share']:.0f} %"
    status = "tremor" if e["tremor"] else e["status"]
    return (f"| {label} | {status} | {e['windows_tremor']} / {e['windows_at_rest']} / {e['windows_total']} | "
            f"{_fmt(e['frequency_hz'])} | {_fmt(a['mean'], 1)} ({_fmt(a['p10'], 1)}–{_fmt(a['p90'], 1)}) | "
            f"{_fmt(d['mean'])} ({_fmt(d['p10'])}–{_fmt(d['p90'])}) | {harmonic} | {modulation} | {share} |")


def wrist_table(doc: dict) -> list[str]:
    """Markdown rows: one per recording of a wrist-path document, then the subject's."""
    lines = [
        "| recording (task) | tremor | windows tremor / at rest / all | frequency Hz | amplitude deg/s (p10–p90) "
        "| amplitude ° (p10–p90) | harmonic Hz (rate ratio) | modulation depth | at-rest windows with tremor |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["recordings"]:
        lines.append(_wrist_row(r["recording"] if r["task"] in ("", r["recording"]) else f"{r['recording']} ({r['task']})", r))
    lines.append(_wrist_row("**all**", doc))
    return lines


def _plot(path: Path, draw) -> Path:
    """Run ``draw(ax)`` on a new 7 × 3.6 in figure and save it as a PNG at ``path``."""
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    draw(ax)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _band_and_peak(ax, band_hz: list[float], peak_hz: float | None) -> None:
    lo, hi = band_hz
    ax.axvspan(lo, hi, color="0.92", zorder=0, label=f"tremor band {lo:g}–{hi:g} Hz")
    if peak_hz:
        ax.axvline(peak_hz, color="k", lw=0.8, ls="--")
        ax.text(peak_hz, ax.get_ylim()[1], f" {peak_hz:.2f} Hz", va="top", fontsize=8)


def wrist_spectrum_figure(doc: dict, path: Path) -> Path:
    """A wrist-path document's summed-axis gyro PSD ((deg/s)²/Hz, log scale) of the windows its
    figures describe and of all windows, the band and the dominant frequency; PNG at ``path``."""
    f = np.asarray(doc["spectrum"]["frequency_hz"])
    sensor = (doc.get("sensor") or {}).get("segment", "wrist")
    labels = {"tremor": "windows with tremor", "at_rest": "windows at rest", "all": "all windows"}

    def draw(ax) -> None:
        for key, psd in doc["spectrum"]["psd_deg2_s2_per_hz"].items():
            ax.semilogy(f, np.maximum(np.asarray(psd), 1e-12), "-" if key != "all" else ":",
                        lw=1.4 if key != "all" else 1.0, label=labels.get(key, key))  # fmt: skip
        _band_and_peak(ax, doc["band_hz"], doc["frequency_hz"] if doc["tremor"] else None)
        ax.set_xlabel("frequency, Hz")
        ax.set_ylabel("gyro PSD, summed over axes, (deg/s)²/Hz")
        ax.set_title(f"{doc['subject']}: {sensor} sensor's angular-rate spectrum ({doc['windows_total']} windows of "
                     f"{doc['window_s']:g} s, {len(doc['recordings'])} recordings)", fontsize=10)
        ax.legend(fontsize=7, loc="upper right")

    return _plot(path, draw)


def wrist_lines(doc: dict, out_dir: Path, heading: str) -> tuple[list[str], Path]:
    """The markdown of a wrist-path document under ``heading`` and its figure."""
    sensor = (doc.get("sensor") or {}).get("segment", "wrist")
    head = (f"tremor at {doc['frequency_hz']:.2f} Hz, {doc['amplitude_deg_s']['mean']:.1f} deg/s "
            f"({doc['amplitude_deg']['mean']:.2f}°) at the {sensor}" if doc["tremor"] else "no tremor found")
    fig = wrist_spectrum_figure(doc, out_dir / f"tremor_{doc['subject']}_wrist.png")
    lines = [f"{heading}: {head}", "",
             f"From the {sensor} sensor's angular rate, per {doc['window_s']:g} s window (docs/tremor.md); "
             "amplitudes are the fundamental's envelope (mean and 10th–90th percentile over the windows with tremor).", "",
             *wrist_table(doc), "", f"![{doc['subject']} {sensor} tremor spectrum]({fig.name})", ""]  # fmt: skip
    return lines, fig


def _ci(d: Mapping[str, Any] | None, digits: int = 1) -> str:
    if not d or d.get("iqm") is None:
        return "–"
    return f"{d['iqm']:.{digits}f} [{_fmt(d.get('ci_low'), digits)}, {_fmt(d.get('ci_high'), digits)}]"


#: The rows of the comparison: controller → label ({subject} is the patient).
COMPARED = {"td7": "TD7 trained on {subject}'s tremor", "td7_generic": "TD7 trained on the generic ranges",
            "oracle": "oracle (privileged)", "classical": "classical (DOB + AR predictor)", "none": "no exoskeleton"}


def on_patient(evaluations: Mapping[str, Mapping[str, Any]], subject: str) -> dict[str, Mapping[str, Any]]:
    """The evaluations of ``evaluations`` run on ``subject``'s tremor with both the patient-trained and
    the generic-trained controller."""
    return {case: m for case, m in evaluations.items()
            if (m.get("tremor") or {}).get("patient") == subject
            and {"td7", "td7_generic"} <= set(m.get("statistics", {}).get("iqm", {}))}


def comparison_table(subject: str, evaluations: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Markdown: per case evaluated on ``subject``'s tremor, each controller's IQM [95 % CI] of the
    tremor-band power removed per tremor axis and on average, voluntary deviation and mean force,
    then the probability of improvement of the patient-trained controller over the generic-trained."""
    lines = []
    for case, m in evaluations.items():
        axes = (m.get("axes") or case).split("-")
        iqm, seeds = m["statistics"]["iqm"], m.get("train_seeds") or []
        named = case if (m.get("axes") or case) == m.get("case", case) else f"{m.get('case')} = {m['axes']}"
        lines += [f"Case {named}, {m.get('ranges', 'test')} ranges around {subject}'s tremor, "
                  f"{m.get('episodes_per_recording')} episode(s) × {len(m.get('recordings') or [])} recording(s), "
                  f"training seeds {seeds}; IQM [95 % CI] over seeds × paired episodes:", "",
                  "| controller | " + " | ".join(f"{j} power removed %" for j in axes)
                  + " | mean % | voluntary deviation ° | mean force N |",
                  "|---|" + "---|" * (len(axes) + 3)]
        for ctrl, label in COMPARED.items():
            st = iqm.get(ctrl)
            if not st:
                continue
            cells = [_ci(st.get(f"power_reduction_pct_{j}")) for j in axes]
            lines.append(f"| {label.format(subject=subject)} | " + " | ".join(cells)
                         + f" | {_ci(st.get('power_reduction_pct'))} | {_ci(st.get('voluntary_deviation_deg'), 2)}"
                         f" | {_ci(st.get('force_mean_n'))} |")
        seed_rows = [(COMPARED[c].format(subject=subject), m["statistics"].get(k) or {})
                     for c, k in (("td7", "seed_medians"), ("td7_generic", "seed_medians_td7_generic"))]
        if all(block.get("power_reduction_pct") for _, block in seed_rows):
            lines += ["", "Each training seed's median (tremor-band power removed % / voluntary deviation °): "
                      + "; ".join(f"{label}: " + ", ".join(
                          f"s{s} {_fmt(block['power_reduction_pct'][s], 1)} / {_fmt(block['voluntary_deviation_deg'].get(s))}"
                          for s in block["power_reduction_pct"]) for label, block in seed_rows) + "."]
        better = m["statistics"].get("improvement", {}).get("td7_over_td7_generic", {})
        p_power, p_dev = better.get("power_reduction_pct"), better.get("voluntary_deviation_deg")
        if p_power and p_dev and p_power.get("p") is not None:
            lines += ["", f"Probability that the patient-trained controller does better on a paired episode "
                          f"[95 % CI]: more tremor-band power removed {p_power['p']:.2f} "
                          f"[{p_power['ci_low']:.2f}, {p_power['ci_high']:.2f}], less voluntary deviation "
                          f"{p_dev['p']:.2f} [{p_dev['ci_low']:.2f}, {p_dev['ci_high']:.2f}]."]
        lines.append("")
    return lines


def tremor_section(paths: Iterable[str | Path], out_dir: str | Path,
                   evaluations: Mapping[str, Mapping[str, Any]] | None = None) -> tuple[str, list[Path]]:
    """(markdown, figure paths) of the report's tremor section for the documents at ``paths``;
    ``evaluations`` (case → summary) add each subject's patient- against generic-trained comparison."""
    out_dir = Path(out_dir)
    docs = [json.loads(Path(p).read_text()) for p in sorted(map(Path, paths))]
    if not docs:
        return "", []
    lines = ["## The patients' tremor", "",
             "Identified by the tremor stage (docs/tremor.md): per joint from the full-rate joint angles where the "
             "subject has upper-arm and forearm sensors, from the wrist (or hand) sensor's angular rate where it has one.", ""]  # fmt: skip
    figures = []
    for doc in docs:
        if doc.get("schema") == WRIST_SCHEMA:
            text, fig = wrist_lines(doc, out_dir, f"### {doc['subject']}")
            lines += text
            figures.append(fig)
            tremor = doc["tremor"]
        else:
            found = ", ".join(f"{a} {doc['joints'][a]['amplitude_deg']:.2f}°" for a in doc["axes"])
            head = f"tremor at {doc['dominant_hz']:.2f} Hz on {found}" if doc["axes"] else "no tremor found"
            lines += [f"### {doc['subject']}: {head}", "", *subject_table(doc), ""]
            fig = spectrum_figure(doc, out_dir / f"tremor_{doc['subject']}.png")
            figures.append(fig)
            lines += [f"![{doc['subject']} tremor spectrum]({fig.name})", ""]
            if doc.get("wrist"):
                text, fig = wrist_lines(doc["wrist"], out_dir, f"#### {doc['subject']}, {doc['wrist']['sensor'].get('segment', 'wrist')} sensor")
                lines += text
                figures.append(fig)
            tremor = bool(doc["axes"])
        compared = on_patient(evaluations or {}, doc["subject"]) if tremor else {}
        if compared:
            lines += [f"#### {doc['subject']}: the controller trained on its tremor against one trained on the "
                      "generic ranges, both on its tremor", "", *comparison_table(doc["subject"], compared)]
    return "\n".join(lines), figures
