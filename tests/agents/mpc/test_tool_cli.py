"""The command lines of the corpus and the audit: help, and clear errors before any work."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import pytest

from negotiation.agents.mpc import audit, corpus


@pytest.mark.parametrize("main", [audit.main, corpus.main])
def test_help_prints_usage_and_does_no_work(
    main: Callable[[Sequence[str] | None], int], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    assert "usage: python -m negotiation.agents.mpc." in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []  # no file named --help


@pytest.mark.parametrize(("args", "message"), [
    (["nowhere", "explicit", "1", "1"], "unknown scenario 'nowhere'; known scenarios: "),
    (["paper-mixed", "quantum", "1", "1"], "invalid choice: 'quantum'"),
    (["paper-mixed", "explicit", "one", "1"], "invalid int value: 'one'"),
    (["paper-mixed", "explicit", "1", "0"], "RUNS must be >= 1, got 0"),
])
def test_the_audit_rejects_bad_arguments(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        audit.main(args)
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def test_the_corpus_needs_its_output_file(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stop:
        corpus.main([])
    assert stop.value.code == 2
    assert "the following arguments are required: OUT.json" in capsys.readouterr().err
