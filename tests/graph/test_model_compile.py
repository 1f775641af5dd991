"""The compiled model: orders, parents, ports and cuts; the registry; overrides; immutability."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vdcgraph.errors import ConfigError
from vdcgraph.graph.load import load_robot, load_robot_text
from vdcgraph.graph.model import Model
from vdcgraph.subsystems import SUBSYSTEM_TYPES

CHAIN = """\
schema_version: 1
name: chain
subsystems:
  tip: {type: end_effector, lambda_f: 1, lambda_m: 2}
  l2: {type: flexible_link, rho: 1, EI: 2, length: 0.75, sections: 50}
  base: {type: base, k_fB: 1, k_mB: 1}
  l1: {type: flexible_link, rho: 1, EI: 2, length: 0.75, sections: 50}
connections:
  - [l1.T, l2.B]
  - [base.T, l1.B]
  - [l2.T, tip.B]
"""


def test_chain_orders_parents_and_cuts():
    m = load_robot_text(CHAIN, "c.yaml")
    assert [s.name for s in m.subsystems] == ["tip", "l2", "base", "l1"]  # file order
    assert m.base_to_tip.tolist() == [2, 3, 1, 0] and m.tip_to_base.tolist() == [0, 1, 3, 2]
    assert m.parent.tolist() == [1, 3, -1, 2] and m.root == 2
    assert [(c.upstream, c.upstream_port, c.downstream, c.downstream_port) for c in m.cuts] == [
        (3, "T", 1, "B"), (2, "T", 3, "B"), (1, "T", 0, "B")]
    l1 = m.subsystem("l1")
    assert (l1.parent, l1.base_port, l1.tip_ports, l1.children, l1.base_cut, l1.tip_cuts) == \
           (2, "B", ("T",), (1,), 1, (0,))
    assert m.of_type("flexible_link") == (m.subsystems[1], m.subsystems[3])
    assert m.index("l2") == 1


BRANCH = """\
schema_version: 1
name: branch
subsystems:
  base: {type: base, k_fB: 1, k_mB: 1}
  hub: {type: test_hub, mass: 2.0}
  a: {type: flexible_link, rho: 1, EI: 2, length: 0.5}
  b: {type: flexible_link, rho: 1, EI: 2, length: 0.5}
  tip_b: {type: end_effector, lambda_f: 1, lambda_m: 1}
  tip_a: {type: end_effector, lambda_f: 1, lambda_m: 1}
connections:
  - [base.T, hub.B]
  - [hub.T2, b.B]
  - [hub.T1, a.B]
  - [b.T, tip_b.B]
  - [a.T, tip_a.B]
task:
  end_effector: tip_a
controller: {type: open_loop}  # a structure test: test_hub has no VDC law, and there are two end effectors
"""


def test_registry_accepts_a_new_type_without_loader_changes(hub_type):
    assert "test_hub" in SUBSYSTEM_TYPES
    m = load_robot_text(BRANCH, "b.yaml")
    hub = m.subsystem("hub")
    assert hub.type == "test_hub" and hub.params.mass == 2.0
    assert hub.tip_ports == ("T1", "T2") and hub.children == (2, 3)  # in tip-port order, not file order
    assert hub.tip_cuts == (2, 1)
    assert m.task.end_effector == "tip_a"


def test_compiled_orders_of_a_branched_tree(hub_type):
    m = load_robot_text(BRANCH, "b.yaml")
    names = [m.subsystems[i].name for i in m.base_to_tip]
    assert names == ["base", "hub", "a", "b", "tip_b", "tip_a"]  # generations, each by index
    assert m.tip_to_base.tolist() == m.base_to_tip.tolist()[::-1]
    pos = {int(i): k for k, i in enumerate(m.base_to_tip)}
    for s in m.subsystems:  # parents come first base-to-tip
        assert s.parent < 0 or pos[s.parent] < pos[s.index]
    assert m.parent.tolist() == [-1, 0, 1, 1, 3, 2]


def test_unknown_test_type_without_registration():
    with pytest.raises(ConfigError, match="unknown subsystem type 'test_hub'"):
        load_robot_text(BRANCH, "b.yaml")


def test_several_end_effectors_need_task_end_effector(hub_type):
    with pytest.raises(ConfigError, match=r"task.end_effector must be given: the robot has several end "
                                          r"effectors \(tip_b, tip_a\)"):
        load_robot_text(BRANCH.replace("task:\n  end_effector: tip_a\n", "task: {}\n"), "b.yaml")


def test_model_is_immutable():
    m = load_robot_text(CHAIN, "c.yaml")
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.name = "x"  # type: ignore[misc]
    with pytest.raises(ValueError):
        m.base_to_tip[0] = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.subsystems[1].params.EI = 3.0  # type: ignore[misc]
    assert isinstance(m.base_to_tip, np.ndarray) and m.base_to_tip.dtype.kind == "i"


def test_source_hash_is_sha256_of_the_bytes():
    import hashlib

    m = load_robot("paper_system1")
    data = open(m.source_path, "rb").read()
    assert m.source_hash == hashlib.sha256(data).hexdigest() and m.source_text == data.decode()


def test_with_overrides_revalidates():
    m = load_robot_text(CHAIN, "c.yaml")
    m2 = m.with_overrides(plant={"zeta": 0.01, "flexible_modes": 2}, simulation={"dt": 2e-3})
    assert (m2.plant.zeta, m2.plant.flexible_modes, m2.simulation.dt) == (0.01, 2, 2e-3)
    assert m2.plant.elements == m.plant.elements and m2.subsystems is m.subsystems
    assert m.plant.zeta == 0.002  # the original is untouched (the default)
    m3 = m.with_overrides(controller={"type": "open_loop", "force": {"type": "constant", "value": 1.0}})
    assert m3.controller.type == "open_loop" and m3.controller.force.value == 1.0
    m4 = m.with_overrides(controller={"base_damper": {"type": "filtered"}})
    assert m4.controller.base_damper.cutoff == 10.0
    with pytest.raises(ConfigError) as info:
        m.with_overrides(plant={"zeta": -1}, simulation={"dt": 0})
    assert str(info.value).splitlines() == ["<override>: plant.zeta must be >= 0 (got -1)",
                                            "<override>: simulation.dt must be > 0 (got 0)"]
    with pytest.raises(ConfigError, match="task.end_effector 'l1' is a flexible_link"):
        m.with_overrides(task={"end_effector": "l1"})
    with pytest.raises(ConfigError, match="'plnat' is not a section"):
        m.with_overrides(plnat={})


def test_dataclasses_replace_also_works():
    m = load_robot_text(CHAIN, "c.yaml")
    m2 = dataclasses.replace(m, plant=dataclasses.replace(m.plant, zeta=0.002))
    assert isinstance(m2, Model) and m2.plant.zeta == 0.002 and m2.index("tip") == 0
