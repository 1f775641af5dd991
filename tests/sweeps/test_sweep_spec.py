"""The sweep file: located errors, the points it expands to, dotted-path overrides."""

from __future__ import annotations

import textwrap

import pytest

import vdcgraph
from vdcgraph.errors import ConfigError
from vdcgraph.sweeps import apply_overrides, bundled_sweeps, load_sweep, load_sweep_text

GOOD = """\
schema_version: 1
name: t
robot: {a: system1_robust, b: paper_system1}
grid:
  link.EI: {logspace: [100, 10000, 3]}
  plant.flexible_modes: [3, all]
samples:
  count: 4
  seed: 7
  parameters:
    plant.zeta: {log_uniform: [1.0e-4, 1.0e-2]}
    plant.rho_scale: {normal: [1.0, 0.05]}
compute: {stability: {modes: 2}, simulate: {duration: 0.5}}
"""


def _errors(text: str) -> list[str]:
    with pytest.raises(ConfigError) as exc:
        load_sweep_text(textwrap.dedent(text), "s.yaml")
    return str(exc.value).splitlines()


def test_points_are_a_product_robot_major_with_common_random_plants():
    sw = load_sweep_text(GOOD, "s.yaml")
    pts = sw.points()
    assert sw.n_points == len(pts) == 2 * 3 * 2 * 4
    assert [p.index for p in pts] == list(range(len(pts)))
    assert pts[0].params["link.EI"] == pytest.approx(100.0) and pts[-1].params["link.EI"] == pytest.approx(1e4)
    assert [p.robot for p in pts[:24]] == ["a"] * 24
    assert pts[4].params["plant.flexible_modes"] == "all" and pts[0].params["plant.flexible_modes"] == 3
    # the same sample number is the same random plant, for every robot and grid point
    assert pts[1].params["plant.zeta"] == pts[1 + 24].params["plant.zeta"] == pts[1 + 8].params["plant.zeta"]
    assert len({p.params["plant.zeta"] for p in pts[:4]}) == 4
    assert all(1e-4 <= p.params["plant.zeta"] <= 1e-2 for p in pts)
    # deterministic: same file, same points; another seed, other points
    assert [p.params for p in load_sweep_text(GOOD, "s.yaml").points()] == [p.params for p in pts]
    other = load_sweep_text(GOOD.replace("seed: 7", "seed: 8"), "s.yaml")
    assert other.points()[0].params["plant.zeta"] != pts[0].params["plant.zeta"]
    assert other.fingerprint != sw.fingerprint
    # simulate asks for noise seeds: each sample gets its own, derived from the sweep seed
    assert sw.overrides(pts[0])["sensors.seed"] == pts[0].seed != pts[1].seed


def test_errors_are_located_one_line_each():
    lines = _errors("""\
        schema_version: 1
        name: bad
        robot: system1_robust
        grid:
          link.EI: {logspace: [0, 1000, 3]}
          plant.zetta: [0.001]
          lnk.EI: [1]
          plant.zeta: {values: [-1, 0.1]}
          link.rho: {linspace: [1, 2, 2.5]}
          EI: [1]
        samples:
          count: 2.5
          parameters:
            plant.EI_scale: {uniforn: [1, 2]}
            plant.rho_scale: {uniform: [2, 1]}
        compute: [stability, simulat]
        colour: red
        """)
    expected = [
        ("s.yaml:5:23:", "logspace needs from and to > 0", "(got 0, 1000)"),
        ("s.yaml:6:17:", "plant.zetta is not a known key", "did you mean 'zeta'"),
        ("s.yaml:7:12:", "lnk.EI names neither a section", "did you mean 'link'"),
        ("s.yaml:8:25:", "plant.zeta must be >= 0", "(got -1)"),
        ("s.yaml:9:31:", "grid.link.rho.linspace[2] must be a whole number", "(got 2.5)"),
        ("s.yaml:10:3:", "grid.EI must be a dotted path", ""),
        ("s.yaml:12:10:", "samples.count must be an integer", "(got 2.5)"),
        ("s.yaml:14:22:", "uniforn is not a known distribution", "did you mean 'uniform'"),
        ("s.yaml:15:32:", "needs low < high", "(got 2, 1)"),
        ("s.yaml:16:22:", "compute[1] must be one of stability, simulate, audit", "(got 'simulat'"),
        ("s.yaml:17:1:", "colour is not a known top-level key", ""),
    ]
    assert len(lines) == len(expected), "\n".join(lines)
    for line, (loc, what, got) in zip(lines, expected):
        assert line.startswith(loc) and what in line and got in line, line


def test_missing_robot_and_bad_robot_name():
    assert any("missing the required key 'robot'" in x for x in _errors("schema_version: 1\nname: x\n"))
    (line,) = _errors("schema_version: 1\nname: x\nrobot: paper_sytem1\n")
    assert line.startswith("s.yaml:3:8:") and "did you mean 'paper_system1'" in line
    (line,) = _errors('schema_version: 1\nname: x\nrobot: {"a/b": system1_robust}\n')
    assert line.startswith("s.yaml:3:9: robot.a/b is not a valid label")


def test_robot_paths_are_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "robots").mkdir()
    text = vdcgraph.load_robot("system1_robust").source_text.replace("name: system1_robust", "name: mine")
    (tmp_path / "robots" / "mine.yaml").write_text(text)
    (tmp_path / "s.yaml").write_text("schema_version: 1\nname: x\nrobot: robots/mine.yaml\n")
    sw = load_sweep(tmp_path / "s.yaml")
    assert sw.robots[0].label == "mine" and sw.robots[0].path == str((tmp_path / "robots" / "mine.yaml").resolve())
    assert sw.n_points == 1 and sw.compute == {"stability": {"modes": 3}}


def test_overrides_by_dotted_path_reach_sections_and_subsystems():
    m = vdcgraph.load_robot("system1_robust")
    m2 = apply_overrides(m, {"link.EI": 250.0, "base.k_fB": 2.0, "plant.zeta": 0.01,
                             "controller.base_damper.cutoff": 8.0})
    assert m2.subsystem("link").params.EI == 250.0 and m.subsystem("link").params.EI == 500.0
    assert m2.subsystem("base").params.k_fB == 2.0 and m2.plant.zeta == 0.01
    assert m2.controller.base_damper.cutoff == 8.0 and m2.controller.base_damper.order == 4
    with pytest.raises(ConfigError, match=r"subsystems.link.EI must be > 0 \(got -1"):
        apply_overrides(m, {"link.EI": -1.0})
    # a subsystem change is held to what the VDC solver can run, as the file itself is
    with pytest.raises(ConfigError, match=r"link.k_v must be 0 with propagation: series"):
        apply_overrides(m, {"link.k_v": 1.0})
    assert apply_overrides(vdcgraph.load_robot("paper_system1"), {"link.k_v": 1.0}).subsystem("link").params.k_v == 1


def test_bundled_sweeps_are_valid():
    names = bundled_sweeps()
    assert {"system1_stiffness", "system2_montecarlo", "system1_map"} <= set(names)
    s1 = load_sweep("system1_stiffness")
    assert [r.label for r in s1.robots] == ["robust", "paper"]
    ei = s1.grid[0].values
    assert ei[0] == pytest.approx(5.0) and ei[-1] == pytest.approx(5e4) and 500.0 in [round(v, 9) for v in ei]
    s2 = load_sweep("system2_montecarlo")
    assert s2.count == 200 and s2.n_points == 400
    zeta = [p.params["plant.zeta"] for p in s2.points()]
    assert min(zeta) >= 5e-4 and max(zeta) <= 1e-2
