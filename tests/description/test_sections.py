"""task / controller / plant / sensors / simulation sections: defaults, variants, refusals, CSV."""

from __future__ import annotations

import pytest
from desc_helpers import VALID, at, errors

from vdcgraph.description.sections import (
    ConstantSignal,
    CsvSignal,
    FilteredDamper,
    Hold,
    Lowpass,
    OpenLoopControllerConfig,
    PlantConfig,
    RestToRest,
    SineTrajectory,
    VdcControllerConfig,
)
from vdcgraph.graph.load import load_robot_text


def load(extra: str, **kw):
    return load_robot_text(VALID + extra, "x.yaml", **kw)


def test_defaults_fill_every_section():
    m = load_robot_text(VALID, "x.yaml")
    assert m.task.trajectory == Hold()
    assert m.controller == VdcControllerConfig()
    # New robots default to the robust law (issue 4): series propagation, low-passed base dampers.
    assert m.controller.propagation == "series"
    assert m.controller.base_damper == FilteredDamper(order=4, cutoff=10.0) and m.controller.tip_lowpass is None
    assert m.plant == PlantConfig(elements=20, flexible_modes="all", zeta=0.002, EI_scale=1.0, rho_scale=1.0)
    assert m.sensors.noise.y0 == 0.0 and m.sensors.seed == 0


def test_trajectories():
    m = load("task:\n  trajectory: {type: rest_to_rest, distance: 0.1, duration: 5}\n")
    assert m.task.trajectory == RestToRest(distance=0.1, duration=5.0, start=0.0)
    m = load("task:\n  trajectory: {type: sine, amplitude: 1e-2, frequency: 0.5}\n")
    assert m.task.trajectory == SineTrajectory(amplitude=0.01, frequency=0.5, phase=0.0, ramp=1.0, start=0.0)


def test_step_trajectory_is_refused_with_the_reason():
    text = VALID + "task:\n  trajectory: {type: step, position: 0.1}\n"
    assert errors(text) == [
        f"{at(text, 'step')}: task.trajectory.type 'step' is refused: a step in the desired tip position makes "
        "a one-sample impulse in the required acceleration that the marching amplifies into kN-level spikes; "
        "use rest_to_rest with a short duration instead"]


def test_trajectory_needs_its_type_and_its_required_keys():
    text = VALID + "task:\n  trajectory: {type: rest_to_rest, distance: 0.1}\n"
    assert errors(text) == [f"{at(text, '{type')}: task.trajectory is missing the required key 'duration' "
                            "(duration of the move [s])"]
    text = VALID + "task:\n  trajectory: {distance: 0.1}\n"
    assert errors(text) == [f"{at(text, '{dist')}: task.trajectory is missing the required key 'type' "
                            "(rest_to_rest | sine | hold)"]


def test_vdc_options_and_damper_forms():
    m = load("controller:\n  propagation: series\n  series_order: 3\n  base_damper: filtered\n")
    assert m.controller.propagation == "series" and m.controller.series_order == 3
    assert m.controller.base_damper == FilteredDamper(order=4, cutoff=10.0)
    m = load("controller:\n  propagation: marching\n  tip_lowpass: {cutoff: 2}\n")  # (the series has no use for it)
    assert m.controller.tip_lowpass == Lowpass(order=4, cutoff=2.0)
    m = load("controller:\n  base_damper: {type: filtered, order: 2, cutoff: 20}\n")
    assert m.controller.base_damper == FilteredDamper(order=2, cutoff=20.0)


def test_bad_choice_suggests():
    text = VALID + "controller:\n  propagation: marchng\n"
    assert errors(text) == [f"{at(text, 'marchng')}: controller.propagation must be one of marching, series "
                            "(got 'marchng'; did you mean 'marching'?)"]


def test_vdc_key_under_open_loop_names_the_type():
    text = VALID + "controller:\n  type: open_loop\n  jet_cutoff: 5\n"
    assert errors(text) == [f"{at(text, 'jet_cutoff')}: controller.jet_cutoff is not an option of controller "
                            "type 'open_loop' (it belongs to 'vdc'); options of 'open_loop': force, moment, torques, bodies"]
    text = VALID + "controller:\n  type: vdc\n  force: {type: constant, value: 1}\n"
    assert errors(text) == [f"{at(text, 'force')}: controller.force is not an option of controller type 'vdc' "
                            "(it belongs to 'open_loop'); options of 'vdc': propagation, series_order, "
                            "jet_cutoff, base_force_law, base_damper, tip_lowpass, damping"]


def test_open_loop_signals(tmp_path):
    (tmp_path / "f.csv").write_text("t,f_B\n0,0\n1,2\n")
    text = VALID + ("controller:\n  type: open_loop\n  force: {type: csv, file: f.csv, column: f_B}\n"
                    "  moment: {type: sine, amplitude: 1, frequency: 20}\n")
    m = load_robot_text(text, "x.yaml", base_dir=tmp_path)
    assert isinstance(m.controller, OpenLoopControllerConfig)
    assert m.controller.force == CsvSignal(file=str((tmp_path / "f.csv").resolve()), column="f_B", time_column="t")
    assert m.controller.moment.frequency == 20.0 and m.controller.moment.offset == 0.0
    assert load("controller: {type: open_loop}\n").controller.force == ConstantSignal(value=0.0)


def test_csv_signal_checks_file_and_columns(tmp_path):
    (tmp_path / "f.csv").write_text("time,f_B\n0,0\n")
    text = VALID + "controller:\n  type: open_loop\n  force: {type: csv, file: f.csv, column: fb}\n"
    lines = errors(text, base_dir=tmp_path)
    assert lines == [  # the defaulted time_column is located at its mapping, which comes first
        f"{at(text, '{type: csv')}: controller.force.time_column 't' is not a column of f.csv (columns: time, f_B)",
        f"{at(text, 'fb}')}: controller.force.column 'fb' is not a column of f.csv; did you mean 'f_B'? "
        "(columns: time, f_B)",
    ]
    text = VALID + "controller:\n  type: open_loop\n  force: {type: csv, file: g.csv, column: f_B}\n"
    (line,) = errors(text, base_dir=tmp_path)
    assert line.startswith(f"{at(text, 'g.csv')}: controller.force.file names no file (looked for ")


def test_flexible_modes_all_or_int():
    assert load("plant: {flexible_modes: 3}\n").plant.flexible_modes == 3
    assert load("plant: {flexible_modes: all}\n").plant.flexible_modes == "all"
    text = VALID + "plant: {flexible_modes: some}\n"
    assert errors(text) == [f"{at(text, 'some')}: plant.flexible_modes must be 'all' or an integer >= 0 "
                            "(got some)"]


def test_filter_cutoff_above_nyquist():
    text = VALID + "controller:\n  jet_cutoff: 600\n"
    assert errors(text) == [f"{at(text, '600')}: controller.jet_cutoff must be below the Nyquist frequency "
                            "1/(2 dt) = 500 Hz (got 600)"]


def test_simulation_shorter_than_one_period():
    text = VALID.replace("duration: 10", "duration: 1e-4")
    assert errors(text) == [f"{at(text, '1e-4')}: simulation.duration must be at least one period dt = 0.001 s "
                            "(got 0.0001)"]


def test_sensors():
    m = load("sensors:\n  noise: {y0: 1e-6, ypl: 2e-6}\n  quantization: 1e-7\n  seed: 42\n")
    assert m.sensors.noise.y0 == 1e-6 and m.sensors.noise.ypl == 2e-6 and m.sensors.noise.yl == 0.0
    assert m.sensors.quantization == 1e-7 and m.sensors.seed == 42
    text = VALID + "sensors: {seed: 1.5}\n"
    assert errors(text) == [f"{at(text, '1.5}')}: sensors.seed must be an integer, not a decimal number (got 1.5)"]


@pytest.mark.parametrize("section", ["task", "controller", "plant", "sensors", "simulation"])
def test_every_section_rejects_unknown_keys(section):
    text = VALID.replace("simulation:\n  dt: 1e-3\n  duration: 10\n", "") + f"{section}:\n  bogus_key: 1\n"
    (line,) = errors(text)
    assert line.startswith(f"{at(text, 'bogus_key')}: {section}.bogus_key is not a known key")
