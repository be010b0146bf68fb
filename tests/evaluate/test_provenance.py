"""The report's header: the configuration named, and every setting that differs from experiment=paper_full."""

from __future__ import annotations

import subprocess

from pipeline.config import compose
from pipeline.evaluate import provenance


def test_differences_list_changed_added_and_removed_settings():
    a = {"sim": {"exo": {"name": "cuff"}, "dt": 0.025}, "cases": ["EFE"], "only_here": 1}
    b = {"sim": {"exo": {"name": "paper"}, "dt": 0.025}, "cases": ["EFE"], "only_there": 2}
    assert provenance.differences(a, b) == [("only_here", 1, None), ("only_there", None, 2), ("sim.exo.name", "cuff", "paper")]


def test_the_paper_configuration_differs_from_itself_in_nothing():
    paper = compose(["experiment=paper_full"])
    described = provenance.describe(paper)
    assert described.differences == []
    assert described.layout == "paper" and described.agent == "td7_paper"


def test_the_default_configuration_is_named_and_its_differences_listed(tmp_path):
    params = compose()
    params["agent"]["lr"] = 0.123  # an override on top of the preset
    described = provenance.describe(params, tmp_path)
    assert described.layout == "cuff" and described.observation == "paper"
    assert described.agent == "td7_budget with 1 setting(s) changed"
    assert described.seeds == params["train"]["seeds"]
    reward = params["sim"]["env"]["reward"]
    assert described.reward == {"form": "relative", **reward["relative"]}
    keys = {k for k, _, _ in described.differences}
    assert {"sim.exo.name", "train.steps", "agent.lr", "sim.env.reward.form"} <= keys
    assert described.revision == "unknown"  # tmp_path is no git checkout
    text = "\n".join(provenance.markdown_lines(described))
    assert "| `agent.lr` | 0.123 | 0.0003 |" in text and "actuator layout: **cuff**" in text


def test_git_revision_names_the_commit_and_uncommitted_changes(tmp_path):
    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "a.txt").write_text("1")
    git("add", "a.txt")
    git("-c", "user.name=t", "-c", "user.email=t@example.invalid", "commit", "-q", "-m", "one")
    rev = provenance.git_revision(tmp_path)
    assert len(rev) >= 7 and "uncommitted" not in rev
    (tmp_path / "a.txt").write_text("2")
    assert provenance.git_revision(tmp_path) == f"{rev} (with uncommitted changes)"


def test_the_study_header_names_the_study_modes_and_the_action(tmp_path):
    study = provenance.describe(compose(["experiment=study"]), tmp_path)
    assert study.observation == "paper, sensor (study)"
    assert study.action == "force actions"
    both = compose(["study.observations=[sensor]", "sim.env.action=torque"])
    described = provenance.describe(both, tmp_path)
    assert described.observation == "paper (per-case stages); sensor (study)"
    assert "torque actions" in "\n".join(provenance.markdown_lines(described))
