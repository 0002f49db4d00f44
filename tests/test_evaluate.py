from __future__ import annotations

import pytest

from larl.evaluate import DEFAULT_CHECKPOINT, main


def test_keep_decider_runs_tracks_and_rejects_bad_input(capsys):
    results = main(["--decider", "keep", "--scenario", "lane-4-density-2.0", "--tracks", "1"])
    assert len(results) == 1 and results[0]["steps"] <= 150
    assert "success rate" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--decider", "keep", "--tracks", "0"])
    with pytest.raises(ValueError, match="lane-7"):
        main(["--decider", "keep", "--scenario", "lane-7-density-1.0"])


def test_committed_checkpoint_drives_a_challenging_episode():
    assert DEFAULT_CHECKPOINT.is_file(), "the default LA-RL checkpoint is committed with the repository"
    (result,) = main(["--decider", "larl", "--scenario", "lane-4-density-2.0", "--tracks", "1"])
    assert result["steps"] == 150 or result["collision"]
    assert result["progress_m"] > 100.0


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        main(["--decider", "larl", "--checkpoint", str(tmp_path / "none.pt")])
