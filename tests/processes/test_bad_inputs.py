"""Every command refuses bad input at its edge, in one line that names what was wrong, with exit
code 2, before it opens a session or starts a process (issue #29 item 2). Each case is run as
a user would run it: a real `sqkf` process, real files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

CLI = [sys.executable, "-m", "sqkf"]
NOWHERE = "tcp/127.0.0.1:9"  # never reached: every case must fail before it connects


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, str]:
    d = tmp_path_factory.mktemp("bad")
    made = {
        "broken.json": '{"width": 900,\n "height": }',
        "list.json": "[1, 2]",
        "typo.json": '{"widht": 900}',
        "out_of_range.json": '{"max_steps": -5}',
        "learner_typo.json": '{"learning_rat": 0.1}',
        "damaged.npz": "PK\x03\x04 not really a zip archive",
        "text.npz": "tables? no",
        "frame.png": "",
    }
    for name, text in made.items():
        (d / name).write_text(text)
    return {name.partition(".")[0]: str(d / name) for name in made} | {"dir": str(d)}


# (argv with {file} placeholders, the file's name without its suffix; words the one line must hold)
CASES = [
    (["robot", "--id", "0", "--connect", "127.0.0.1:7447"], ["--connect", "no protocol", "tcp/127.0.0.1:7447"]),
    (["monitor", "--connect", "tcp/127.0.0.1"], ["--connect", "HOST:PORT"]),
    (["record", "x.mcap", "--connect", "tcp/127.0.0.1:70000"], ["--connect", "port '70000'"]),
    (["env", "--listen", "tpc/0.0.0.0:7447"], ["--listen", "unknown protocol 'tpc'"]),
    (["router", "--listen", "tcp/:7447"], ["--listen", "HOST:PORT"]),
    (["train", "--out", "{dir}/t.npz", "--world-config", "{broken}"],
     ["--world-config", "broken.json", "not JSON", "line 2"]),
    (["train", "--out", "{dir}/t.npz", "--world-config", "{list}"],
     ["--world-config", "list.json", "JSON object", "list"]),
    (["train", "--out", "{dir}/t.npz", "--world-config", "{typo}"],
     ["typo.json", "unknown field 'widht'", "did you mean 'width'", "valid fields"]),
    (["run", "--world-config", "{out_of_range}"], ["out_of_range.json", "max_steps"]),
    (["train", "--out", "{dir}/t.npz", "--learner-config", "{learner_typo}"],
     ["learner_typo.json", "unknown field 'learning_rat'", "did you mean 'learning_rate'"]),
    (["train", "--out", "{dir}/t.npz", "--world-config", "{dir}/missing.json"], ["missing.json", "cannot read"]),
    (["run", "--tables", "{damaged}"], ["damaged.npz", "damaged"]),
    (["run", "--tables", "{dir}/nope.npz"], ["nope.npz", "no such table file"]),
    (["robot", "--id", "0", "--connect", NOWHERE, "--tables", "{text}"], ["text.npz", "damaged"]),
    (["evaluate", "--tables", "{damaged}"], ["damaged.npz", "damaged"]),
    (["run", "--tables", "{damaged}", "--train", "5"], ["--tables and --train"]),
    (["run", "--train", "0", "--save", "{dir}/s.npz"], ["--save", "nothing is trained"]),
    (["run", "--record", "{dir}/no/such/folder/r.mcap"], ["--record", "no folder"]),
    (["train"], ["--out", "required"]),
    (["experiment", "thesis"], ["--out", "required"]),
    (["experiment", "thesis", "--out", "{dir}/x", "--jobs", "2", "--cluster", "127.0.0.1:1"],
     ["--jobs 2 and --cluster", "leave --jobs out"]),
    (["experiment", "thesis", "--out", "{dir}/x", "--jobs", "0"], ["--jobs", "at least 1"]),
    (["robot", "--connect", NOWHERE], ["--id", "required"]),
    (["robot", "--id", "0", "--learner", "sqfk"], ["--learner", "invalid choice: 'sqfk'"]),
    (["robot", "--id", "3", "--robots", "3", "--connect", NOWHERE], ["--id", "3", "0..2"]),
    (["vision", "calibrate", "{frame}"], ["--out", "required"]),
    (["vision"], ["serve", "calibrate"]),
]


@pytest.mark.parametrize("argv, words", CASES, ids=[" ".join(c[0][:3]) for c in CASES])
def test_bad_input_is_refused_in_one_line_with_exit_code_2(files, argv, words):
    """One line on stderr, naming the option or file and what is wrong; nothing on stdout; no
    traceback; exit code 2 (argparse's code for a usage error)."""
    args = [a.format(**files) if "{" in a else a for a in argv]
    done = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=60, cwd=files["dir"])
    said = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2, done.stdout + done.stderr
    assert "Traceback" not in done.stderr and done.stdout.strip() == "", done.stdout + done.stderr
    assert len(said) == 1, said
    for word in words:
        assert word in said[0], said[0]
    assert not Path(files["dir"], "t.npz").exists()  # a refused command wrote nothing
