"""Output paths are refused before any work: exit 2, one line naming the option."""

import pytest

import mlrt_design.sim as sim
from mlrt_design.cli import main
from mlrt_design.cli._paths import require_output_file
from mlrt_design.errors import MlrtInputError


def _must_not_run(*args, **kwargs):
    raise AssertionError("the command started its work before checking the output path")


@pytest.mark.parametrize(
    "argv, option",
    [
        (
            ["simulate", "--controller", "M1", "--scenario", "track1-none", "--plot", "{tmp}/no/x.png"],
            "--plot",
        ),
        (["simulate", "--controller", "M1", "--scenario", "track1-none", "--plot", "{tmp}/x.svg"], "--plot"),
        (["paper", "--out", "{tmp}/afile/sub"], "--out"),
    ],
)
def test_bad_output_path_exits_2_before_running(tmp_path, capsys, monkeypatch, argv, option):
    monkeypatch.setattr(sim, "simulate", _must_not_run)
    monkeypatch.setattr(sim, "run_paper_suite", _must_not_run)
    (tmp_path / "afile").write_text("not a folder")
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"`{option}`" in err[0], err


def test_require_output_file_checks_suffix_folder_and_kind(tmp_path):
    assert require_output_file(tmp_path / "a.PNG", "--plot", ".png").name == "a.PNG"
    with pytest.raises(MlrtInputError, match=r"\.png file"):
        require_output_file(tmp_path / "a.pdf", "--plot", ".png")
    with pytest.raises(MlrtInputError, match="existing folder"):
        require_output_file(tmp_path / "no" / "a.png", "--plot", ".png")
    (tmp_path / "d.png").mkdir()
    with pytest.raises(MlrtInputError, match="which is a directory"):
        require_output_file(tmp_path / "d.png", "--plot", ".png")
