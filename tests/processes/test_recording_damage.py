"""Recordings that are damaged or unfinished (issue #19): a file cut short is read up to where
it ends, a recorder killed before closing leaves a ``.part`` that the error names, and a
file that is not MCAP is refused in one line. The recordings hold the step protocol's
traffic (§6.3)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from transport.mcap_log import Recorder, RecordingError, read_log

CLI = [sys.executable, "-m", "sqkf"]


def test_a_recording_cut_short_is_read_up_to_where_it_ends(recording_path, tmp_path):
    """The first 60 % of a recording's bytes (no index, no footer) still give its early messages, in order."""
    whole = list(read_log(recording_path))
    chunked = tmp_path / "chunked.mcap"  # the same messages in 4 KiB chunks, as a recorder flushes them
    with Recorder(chunked, chunk_size=4096) as rec:
        for m in whole:
            rec.write(m.key, m.payload, m.log_time_ns)
    cut = tmp_path / "cut.mcap"
    data = chunked.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    salvaged = list(read_log(cut))
    assert 0 < len(salvaged) < len(whole)
    assert [m.log_time_ns for m in salvaged] == sorted(m.log_time_ns for m in salvaged)
    assert {(m.key, m.payload) for m in salvaged} <= {(m.key, m.payload) for m in whole}


def test_rendering_a_recording_whose_recorder_was_killed_names_the_part_file(recording_path, tmp_path):
    """Only ``crash.mcap.part`` exists (the recorder got SIGKILL): exit 2, one line naming it and what to do."""
    part = tmp_path / "crash.mcap.part"
    part.write_bytes(recording_path.read_bytes()[:5000])
    done = subprocess.run([*CLI, "render", str(tmp_path / "crash.mcap"), "--out", str(tmp_path / "x.png")],
                          capture_output=True, text=True, timeout=120)
    said = " ".join((done.stdout + done.stderr).split())
    assert done.returncode == 2 and str(part) in said and "mcap recover" in said and "Traceback" not in said


def test_a_file_that_is_not_mcap_is_refused():
    """Random bytes named .mcap: a `RecordingError` saying it is not a recording, not a length overflow."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        junk = Path(d) / "junk.mcap"
        junk.write_bytes(bytes(range(256)) * 40)
        with pytest.raises(RecordingError, match="not an MCAP recording"):
            list(read_log(junk))
