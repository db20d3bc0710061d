"""Command-line argument handling and exit codes that need no simulation (docs/interfaces.md: 0 / 1 / 2)."""
from __future__ import annotations

import pytest

from pysim import cli, scenario as S


def test_scenarios_lists_every_builtin(capsys):
    assert cli.main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in S.builtin_names():
        assert name in out


@pytest.mark.parametrize("args, needle", [
    (["run", "no-such-scenario"], "expected a built-in name"),
    (["run", "paper", "--seed", "-3"], "--seed"),
    (["run", "paper", "--duration", "0"], "--duration"),
    (["run", "paper", "--duration", "nan"], "--duration"),
    (["run", "paper", "--duration", "0.0005"], "whole number of steps"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    assert cli.main(args + ["--out", str(out)]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_scenario_file_exits_2_naming_file_and_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[detector]\ncounter_offset = 2.5\n')
    out = tmp_path / "out"
    assert cli.main(["run", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "detector.counter_offset" in err and "2.5" in err
    assert not out.exists()


def test_out_must_be_a_folder(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("x")
    assert cli.main(["run", "paper", "--out", str(target)]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert target.read_text() == "x"


def test_argument_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["run", "paper", "--seed", "abc"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        cli.main([])
    assert e.value.code == 2


def test_progress_bar_draws_only_on_a_terminal():
    import io

    class Tty(io.StringIO):
        def isatty(self):
            return True

    plain, tty = io.StringIO(), Tty()
    for stream in (plain, tty):
        bar = cli.ProgressBar(stream, 1e-3)
        bar(0, 100)
        bar(100, 100)
    assert plain.getvalue() == ""
    assert "100.0%" in tty.getvalue()
