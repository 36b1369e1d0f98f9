"""Data generation given a count it cannot make stops with the option named, before writing anything."""

from __future__ import annotations

import pytest


@pytest.mark.parametrize("option, value", [("--images", "0"), ("--workers", "0"), ("--shard-size", "-5"), ("--seed", "-1")])
def test_data_generation_refuses_a_count_it_cannot_make_before_writing_anything(tmp_path, capsys, option, value):
    from perception.learning.generate import main

    out = tmp_path / "synth"
    with pytest.raises(SystemExit) as exited:
        main(["--out", str(out), "--images", "2", option, value])
    assert exited.value.code == 2 and option in capsys.readouterr().err
    assert not out.exists()
