"""Background sweeps of registered cases: journal keys, options, resumption (validation.md §1).

The cases are replaced by recorders of their calls: these tests check what the sweep passes
and journals; the presses' own resumption is tested in test_checkpoint.py.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from validation import sweep
from validation.checkpoint import PressCheckpoint
from validation.journal import read_journal
from validation.result import CaseResult


@pytest.fixture
def fake_case(monkeypatch):
    """Replace the wheel case's runner with a recorder of its calls."""
    calls: list[tuple[float, dict]] = []

    def runner(spacing: float, out_dir: Path, progress: bool, **options) -> CaseResult:
        calls.append((spacing, options))
        return CaseResult("wheel-drawbar", spacing, [])

    class Case:
        resumable = False

        def runner(self):
            return runner

    monkeypatch.setitem(sweep.CASES, "wheel-drawbar", Case())
    return calls


def test_a_plans_options_reach_the_case_and_its_key(fake_case, tmp_path) -> None:
    journal = tmp_path / "journal.jsonl"
    sweep.run_case_plan("wheel-2cm-frictionless", journal, tmp_path)
    assert fake_case == [(0.02, {"body_slip": "free_slip"})]
    assert [r["key"] for r in read_journal(journal)] == ["case/wheel-drawbar/d0=0.02/free_slip"]


def test_a_journaled_case_is_not_run_again_and_plans_do_not_collide(fake_case, tmp_path) -> None:
    journal = tmp_path / "journal.jsonl"
    sweep.run_case_plan("wheel-2cm", journal, tmp_path)
    sweep.run_case_plan("wheel-2cm", journal, tmp_path)
    sweep.run_case_plan("wheel-2cm-frictionless", journal, tmp_path)
    assert fake_case == [(0.02, {}), (0.02, {"body_slip": "free_slip"})]
    assert len(read_journal(journal)) == 2


@pytest.mark.parametrize("resumed_at", [None, 0.4])
def test_a_resumable_case_gets_a_checkpoint_beside_the_journal_deleted_once_journaled(
    monkeypatch, tmp_path, resumed_at: float | None
) -> None:
    """The case receives a checkpoint named after its key in ``<journal>.checkpoints``; the
    record says from when a rerun resumed it, and the file is gone after the record."""
    journal = tmp_path / "journal.jsonl"
    given: list[PressCheckpoint] = []

    def runner(spacing, out_dir, progress, checkpoint: PressCheckpoint, **options) -> CaseResult:
        checkpoint.path.parent.mkdir(parents=True, exist_ok=True)
        checkpoint.path.write_bytes(b"saved press")
        checkpoint.resumed_at = resumed_at
        given.append(checkpoint)
        return CaseResult("cylinder-penetration", spacing, [])

    class Case:
        resumable = True

        def runner(self):
            return runner

    monkeypatch.setitem(sweep.CASES, "cylinder-penetration", Case())
    sweep.run_case_plan("cylinder-compression-2cm", journal, tmp_path)
    key = "case/cylinder-penetration/d0=0.02/triaxial_compression"
    (checkpoint,) = given
    assert checkpoint.label == key
    assert checkpoint.path == tmp_path / "journal.jsonl.checkpoints" / (
        "case_cylinder-penetration_d0=0.02_triaxial_compression.npz"
    )
    assert not checkpoint.path.exists()
    (record,) = read_journal(journal)
    assert record["key"] == key
    assert record.get("resumed_at_s") == resumed_at


def test_a_checkpoint_left_beside_a_journaled_case_is_deleted(fake_case, tmp_path) -> None:
    """A kill between the record and the checkpoint's deletion leaves the file; the next
    sweep skips the case and deletes it."""
    journal = tmp_path / "journal.jsonl"
    sweep.run_case_plan("wheel-2cm", journal, tmp_path)
    left = sweep.checkpoint_path(journal, "case/wheel-drawbar/d0=0.02")
    left.parent.mkdir(parents=True)
    left.write_bytes(b"saved press")
    sweep.run_case_plan("wheel-2cm", journal, tmp_path)
    assert fake_case == [(0.02, {})]
    assert not left.parent.exists()
