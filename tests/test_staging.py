"""The main job never loses the user's files: `rheo validate` swaps a complete report into
--out, keeps what it did not write, and leaves the previous report whole when stopped."""
import shutil

import pytest

from rheo_cli.main import main
from validation.campaigns.staging import MANIFEST, StagedFolder


def report(folder, text, figures):
    with StagedFolder(folder) as stage:
        (stage / "report.md").write_text(text)
        (stage / "figures").mkdir()
        for name in figures:
            (stage / "figures" / name).write_text(name)


def test_the_swap_replaces_its_own_files_and_keeps_the_users(tmp_path):
    out = tmp_path / "out"
    report(out, "first", ["a.png", "b.png"])
    (out / "mine.txt").write_text("user")
    (out / "figures" / "my_plot.png").write_text("user")
    report(out, "second", ["a.png"])                    # b.png is no longer drawn
    assert (out / "report.md").read_text() == "second"
    assert not (out / "figures" / "b.png").exists()     # the previous report's, gone
    assert (out / "mine.txt").read_text() == "user" and (out / "figures" / "my_plot.png").read_text() == "user"
    assert [p.name for p in tmp_path.iterdir()] == ["out"]   # no stage left behind


def test_a_failed_report_leaves_the_previous_one_whole(tmp_path):
    out = tmp_path / "out"
    report(out, "first", ["a.png"])
    before = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(KeyboardInterrupt):
        with StagedFolder(out) as stage:
            (stage / "report.md").write_text("half")
            raise KeyboardInterrupt
    assert {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_a_manifest_cannot_point_outside_the_folder(tmp_path):
    out = tmp_path / "out"
    report(out, "first", [])
    (tmp_path / "precious.txt").write_text("keep")
    (out / MANIFEST).write_text('["../precious.txt", "/etc/hostname", "report.md"]')
    report(out, "second", [])
    assert (tmp_path / "precious.txt").read_text() == "keep"


def test_rheo_validate_keeps_a_user_file_and_survives_ctrl_c(tmp_path, monkeypatch, model_made_runs,
                                                            validated_report):
    runs = model_made_runs
    # The suite's one `rheo validate` on the model-made runs (conftest.py: validated_report)
    # ran into an out folder holding the user's figures/my_plot.png; read-only here, so
    # the interrupted run below goes into a copy of it.
    assert validated_report.status == 0, validated_report.stderr
    assert (validated_report.out / "figures" / "my_plot.png").read_bytes() == b"user"
    out = tmp_path / "out"
    shutil.copytree(validated_report.out, out)
    assert (out / "figures" / "my_plot.png").read_bytes() == b"user"
    before = {str(p): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert str(out / "report.md") in before and len(before) > 8

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr("validation.scoring.report.draw_figures", interrupted)   # late: after every data file
    assert main(["validate", "--runs", str(runs), "--out", str(out), "--no-model-figures"]) == 3   # interrupted
    assert {str(p): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
