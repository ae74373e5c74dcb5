"""Ctrl-C stops ``klfd run`` in every window where Python loses it
(workstation/interrupts.py): inside a finaliser, swallowed by a stage, and when
the process started with SIGINT ignored. The stages are stand-ins for the
stage functions (the real chain runs in tests/workstation/test_pipeline.py); the
signal, handler and ledger are real."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from workstation.chain import PROFILES, run_chain

TINY = PROFILES["tiny"]


class _Finalised:
    """Sends SIGINT to this process from its own finaliser, as a garbage
    collected Rerun stream's ``__del__`` can be running when Ctrl-C comes."""

    def __del__(self):
        signal.raise_signal(signal.SIGINT)
        deadline = time.monotonic() + 0.05
        while time.monotonic() < deadline:  # Python code runs here, where a raised interrupt would be dropped
            pass


def _stages(first_stage):
    """A stand-in for the stage functions: ``first_stage`` for the first
    stage, 0 for the others; returns it and the list of the stages run."""
    ran = []

    def fake_run(stage):
        ran.append(stage.name)
        if len(ran) == 1:
            try:
                return first_stage()
            except KeyboardInterrupt:  # as workstation.command_errors does
                return 130
        return 0

    return fake_run, ran


def _ledger(run_dir):
    return json.loads((run_dir / "run.json").read_text())["stages"]


def test_an_interrupt_inside_a_finaliser_stops_the_chain(tmp_path):
    def stage():
        _Finalised()  # freed at once: its __del__ runs here
        time.sleep(2.0)  # the interrupt, delivered again after the finaliser, ends this
        return 0

    command, ran = _stages(stage)
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN where the test run itself started in the background
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        run_chain(tmp_path / "run", TINY, run_stage=command)
    assert time.monotonic() - started < 1.5
    assert len(ran) == 1
    assert _ledger(tmp_path / "run")["teach-scoop"] == {
        "status": "failed", "parameters": _ledger(tmp_path / "run")["teach-scoop"]["parameters"],
        "reason": "interrupted"}
    assert signal.getsignal(signal.SIGINT) is before  # put back


def test_an_interrupt_a_stage_swallows_still_stops_the_chain(tmp_path):
    def stage():
        try:
            signal.raise_signal(signal.SIGINT)
            time.sleep(0.1)
        except KeyboardInterrupt:
            pass  # a library that carries on
        return 0

    command, ran = _stages(stage)
    with pytest.raises(KeyboardInterrupt):
        run_chain(tmp_path / "run", TINY, run_stage=command)
    assert len(ran) == 1
    assert _ledger(tmp_path / "run")["teach-scoop"]["status"] == "failed"


def test_klfd_run_started_with_sigint_ignored_still_stops(tmp_path):
    """A background job of a non-interactive shell inherits SIGINT ignored;
    the chain's own handler makes ``kill -INT`` stop it all the same."""
    script = textwrap.dedent(f"""
        import signal, sys, time
        from workstation.chain import PROFILES, run_chain

        def stage(planned):
            print("stage", flush=True)
            time.sleep(30)
            return 0

        try:
            run_chain({str(tmp_path / "run")!r}, PROFILES["tiny"], run_stage=stage)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(130)
    """)
    process = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        assert process.stdout.readline().strip() == "stage"
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=10) == 130
        assert process.stdout.read().strip() == "interrupted"
    finally:
        process.kill()
        process.wait()


def test_stages_done_are_kept_on_the_next_run_whatever_the_profile_holds(tmp_path):
    """The ledger stores a stage's parameters as JSON; the quick profile's
    tuple (``small_skills``) reads back as a list and must still match, so
    a second run redoes nothing (the stand-in stages record every call)."""
    profile = PROFILES["quick"]
    assert isinstance(profile.small_skills, tuple) and profile.small_skills
    ran = []

    def stand_in(stage):
        ran.append(stage.name)
        return 0

    run_chain(tmp_path / "run", profile, run_stage=stand_in)
    assert "teach-scoop_pour" in ran and "evaluate-scoop_pour" in ran
    first = len(ran)
    run_chain(tmp_path / "run", profile, run_stage=stand_in)
    assert len(ran) == first, ran[first:]
