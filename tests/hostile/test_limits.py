"""Unit tests of the pieces behind the hostile-input corpus: limits, hashing, atomic writes, signals."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import pytest

from vdcgraph import interrupts
from vdcgraph.description.limits import MAX_STEPS, plant_coordinates, subsystem_table
from vdcgraph.description.loader import source_hash
from vdcgraph.errors import ConfigError
from vdcgraph.files import atomic_open, prepare_out_dir, write_atomic
from vdcgraph.graph.load import load_robot, load_robot_text

ROBOTS = Path(__file__).resolve().parents[2] / "robots"
sys.path.insert(0, str(Path(__file__).resolve().parent))  # the corpus's robot texts


@pytest.mark.parametrize("name", sorted(p.stem for p in ROBOTS.glob("*.yaml")))
def test_plant_coordinates_count_what_the_assembly_makes(name):
    from vdcgraph.plant.assembly import assemble

    model = load_robot(ROBOTS / f"{name}.yaml")
    asm = assemble(model)
    n_z, _ = plant_coordinates(subsystem_table(model.subsystems), int(model.plant.elements))
    assert n_z == asm.n_z


def test_hash_is_over_the_text_with_or_without_a_bom(tmp_path):
    text = (ROBOTS / "paper_system1.yaml").read_text()
    (tmp_path / "a.yaml").write_bytes(text.encode())
    (tmp_path / "b.yaml").write_bytes(b"\xef\xbb\xbf" + text.encode())
    a, b = load_robot(tmp_path / "a.yaml"), load_robot(tmp_path / "b.yaml")
    assert a.source_hash == b.source_hash == source_hash(text)
    import hashlib

    assert a.source_hash == hashlib.sha256((tmp_path / "a.yaml").read_bytes()).hexdigest()  # sha256sum agrees


def test_step_bound_is_located_and_says_why():
    text = (ROBOTS / "paper_system1.yaml").read_text().replace("duration: 60.0", "duration: 1e7")
    with pytest.raises(ConfigError) as info:
        load_robot_text(text, "p.yaml")
    msg = str(info.value)
    assert msg.startswith("p.yaml:") and f"more than the {MAX_STEPS}" in msg and "(each step is logged" in msg


def test_flexible_modes_beyond_the_mesh_is_an_error():
    text = (ROBOTS / "paper_system1.yaml").read_text().replace("flexible_modes: 3 ", "flexible_modes: 41 ")
    with pytest.raises(ConfigError, match=r"mesh has: 20 elements per link give 40 \(got 41"):
        load_robot_text(text, "p.yaml")
    assert load_robot_text(text.replace("flexible_modes: 41 ", "flexible_modes: 40 "), "p.yaml")


def test_atomic_write_leaves_no_temporary_and_keeps_the_old_file_on_error(tmp_path):
    target = tmp_path / "f.txt"
    write_atomic(target, "one\n")
    with pytest.raises(RuntimeError), atomic_open(target, "w") as fh:
        fh.write("half")
        raise RuntimeError("stop")
    assert target.read_text() == "one\n" and os.listdir(tmp_path) == ["f.txt"]


def test_out_dir_refusals_name_the_flag(tmp_path):
    (tmp_path / "file").write_text("x")
    for bad, why in ((tmp_path / "file", "exists and is not a folder"), (tmp_path / "file" / "sub", "cannot be"),
                     ("a\0b", "NUL")):
        with pytest.raises(ConfigError, match=why) as info:
            prepare_out_dir(bad, "--out")
        assert str(info.value).startswith("--out ")
    assert prepare_out_dir(tmp_path / "new" / "dir").is_dir()


def test_first_signal_while_polling_only_sets_the_flag():
    with interrupts.handle_signals():
        with interrupts.polling():
            os.kill(os.getpid(), signal.SIGTERM)
            assert interrupts.requested() == signal.SIGTERM
        with pytest.raises(interrupts.Interrupted) as info:  # outside a polling loop: raised at once
            os.kill(os.getpid(), signal.SIGINT)
        assert info.value.exit_code == 130
    assert interrupts.requested() is None


def _load_error(text: str) -> str:
    with pytest.raises(ConfigError) as info:
        load_robot_text(text, "x.yaml")
    return str(info.value)


def test_yaml_refusals_are_located_and_quick():
    import time

    import corpus

    t0 = time.perf_counter()
    assert "refused as an alias bomb" in _load_error(corpus.BILLION_LAUGHS)
    assert time.perf_counter() - t0 < 10
    assert _load_error(corpus.minimal(rho="!weird 0.95")).startswith("x.yaml:5:")
    assert "nested more than 64 deep" in _load_error("a: " + "[" * 100 + "]" * 100 + "\n")
    assert "an integer of 5000 digits" in _load_error(corpus.minimal(sections="9" * 5000))
    msg = _load_error(corpus.minimal(sections="9" * 5000))
    assert max(map(len, msg.splitlines())) < 300  # the value is shortened, not quoted whole


@pytest.mark.parametrize("name", ["../../x", "..", "/tmp/x", "a\\0b", "n" * 65, "a b", "-rf", ".hidden"])
def test_unsafe_names_are_refused(name):
    text = corpus_minimal(f'"{name}"')
    msg = _load_error(text)
    assert msg.startswith("x.yaml:2:7: name must be a plain name") and "runs/<name>" in msg


def corpus_minimal(name: str) -> str:
    import corpus

    return corpus.minimal(name=name)


def test_csv_signal_outside_the_folder_needs_the_opt_in(tmp_path):
    import corpus

    robot_dir = tmp_path / "robot"
    robot_dir.mkdir()
    (tmp_path / "secret.csv").write_text("t,f\n0,TOPSECRET\n")
    text = corpus._open_loop_csv("", file=str(tmp_path / "secret.csv"))
    (robot_dir / "r.yaml").write_text(text)
    with pytest.raises(ConfigError, match="outside the robot file's folder") as info:
        load_robot(robot_dir / "r.yaml")
    assert "TOPSECRET" not in str(info.value)
    (robot_dir / "r.yaml").write_text(corpus._open_loop_csv("", file=str(tmp_path / "secret.csv"),
                                                            extra=", allow_outside: true"))
    with pytest.raises(ConfigError, match=r"line 2, column 'f': must be a finite number") as info:
        load_robot(robot_dir / "r.yaml")
    assert "TOPSECRET" not in str(info.value)  # a foreign file's contents are never quoted
