"""One test per class of bad input: the message and its file:line:col."""

from __future__ import annotations

import pytest
from desc_helpers import VALID, at, errors

from vdcgraph.errors import ConfigError, ConfigErrors
from vdcgraph.graph.load import load_robot, load_robot_text


def test_valid_text_loads_with_numbers_written_1e_minus_3():
    m = load_robot_text(VALID, "x.yaml")
    assert m.simulation.dt == 1e-3 and isinstance(m.simulation.dt, float)
    assert m.simulation.duration == 10.0 and isinstance(m.simulation.duration, float)
    assert m.subsystem("link").params.EI == 500.0


@pytest.mark.parametrize("written, value", [("1e-3", 1e-3), ("1E5", 1e5), (".5e-2", 0.005), ("1.0e3", 1000.0),
                                            ("-2.5E-1", -0.25), ("3", 3.0)])
def test_exponent_numbers_are_numbers(written, value):
    text = VALID.replace("EI: 500", f"EI: {written}")
    if value <= 0:
        assert errors(text) == [f"{at(text, written)}: subsystems.link.EI must be > 0 (got {written})"]
    else:
        assert value == load_robot_text(text, "x.yaml").subsystem("link").params.EI


def test_yaml_syntax_error_is_located():
    text = VALID.replace("  - [link.T, tip.B]", "  - [link.T, tip.B")
    (line,) = errors(text)
    assert line.startswith("x.yaml:")
    assert "YAML syntax error" in line
    # PyYAML notices the unclosed flow sequence where the next block starts (line 21, 'simulation:')
    assert line.startswith(at(text, "simulation:"))


def test_tab_indentation_is_a_located_syntax_error():
    text = VALID.replace("    rho: 0.95", "\trho: 0.95")
    (line,) = errors(text)
    assert line.startswith(at(text, "\trho")) and "YAML syntax error" in line


def test_duplicate_key_is_reported_at_the_second_one():
    text = VALID.replace("    EI: 500\n", "    EI: 500\n    EI: 400\n")
    assert errors(text) == [
        f"{at(text, 'EI: 400')}: duplicate key 'EI' (first given at line 11; YAML would silently keep only "
        "the last one)"]


def test_unknown_key_suggests_the_nearest():
    text = VALID.replace("    sections: 100", "    sectoins: 100")
    assert errors(text) == [f"{at(text, 'sectoins')}: subsystems.link.sectoins is not a known key; "
                            "did you mean 'sections'?"]


def test_unknown_key_without_near_match_lists_the_known_ones():
    text = VALID.replace("  duration: 10", "  duration: 10\n  wobble: 3")
    assert errors(text) == [f"{at(text, 'wobble')}: simulation.wobble is not a known key "
                            "(known keys: dt, duration)"]


def test_unknown_top_level_key():
    text = VALID + "contoller: {type: vdc}\n"
    assert errors(text) == [f"{at(text, 'contoller')}: contoller is not a known top-level key; "
                            "did you mean 'controller'?"]


def test_missing_required_key_names_it_with_unit():
    text = VALID.replace("    EI: 500\n", "")
    assert errors(text) == [f"{at(text, 'type: flexible_link')}: subsystems.link is missing the required key "
                            "'EI' (bending stiffness [N m^2])"]


def test_missing_required_top_level_key():
    text = VALID.replace("name: t\n", "")
    assert errors(text) == ["x.yaml:1:1: the document is missing the required key 'name'"]


def test_string_where_number_expected():
    text = VALID.replace("EI: 500", "EI: stiff")
    assert errors(text) == [f"{at(text, 'stiff')}: subsystems.link.EI must be a number (got string 'stiff')"]


def test_quoted_number_is_refused_with_a_hint():
    text = VALID.replace("EI: 500", "EI: '500'")
    assert errors(text) == [f"{at(text, chr(39) + '500')}: subsystems.link.EI must be a number "
                            "(got the quoted string '500'; remove the quotes)"]


def test_float_where_int_expected():
    text = VALID.replace("sections: 100", "sections: 100.0")
    assert errors(text) == [f"{at(text, '100.0')}: subsystems.link.sections must be an integer, not a decimal "
                            "number (got 100.0)"]


def test_yes_no_read_as_boolean_where_a_number_is_wanted():
    text = VALID.replace("    sections: 100", "    sections: 100\n    k_v: no")
    assert errors(text) == [f"{at(text, 'no', text.count('no') - 1)}: subsystems.link.k_v must be a number "
                            "(got boolean 'no': YAML 1.1 reads yes/no/on/off/true/false as booleans)"]


def test_yes_no_read_as_boolean_where_a_string_is_wanted():
    text = VALID.replace("name: t", "name: off")
    assert errors(text) == [f"{at(text, 'off')}: name must be a string (got boolean 'off': YAML 1.1 reads "
                            "yes/no/on/off/true/false as booleans; quote it: 'off')"]


def test_octal_looking_integer_is_refused():
    text = VALID.replace("sections: 100", "sections: 010")
    (line,) = errors(text)
    assert line.startswith(at(text, "010")) and "octal number 8" in line


@pytest.mark.parametrize("old, new, path, bound", [
    ("EI: 500", "EI: -3", "subsystems.link.EI", "> 0"),
    ("rho: 0.95", "rho: 0", "subsystems.link.rho", "> 0"),
    ("length: 1.5", "length: -1.5", "subsystems.link.length", "> 0"),
    ("sections: 100", "sections: 1", "subsystems.link.sections", ">= 2"),
    ("k_fB: 10.0", "k_fB: -1", "subsystems.base.k_fB", ">= 0"),
    ("lambda_m: 1.0", "lambda_m: -0.5", "subsystems.tip.lambda_m", ">= 0"),
    ("dt: 1e-3", "dt: 0", "simulation.dt", "> 0"),
    ("dt: 1e-3", "dt: -1e-3", "simulation.dt", "> 0"),
])
def test_out_of_range(old, new, path, bound):
    text = VALID.replace(old, new)
    value = new.split(": ")[1]
    assert errors(text) == [f"{at(text, new, skip=len(new) - len(value))}: {path} must be {bound} (got {value})"]


def test_nan_is_not_a_valid_value():
    text = VALID.replace("EI: 500", "EI: .nan")
    assert errors(text) == [f"{at(text, '.nan')}: subsystems.link.EI must be a finite number (got .nan)"]


def test_unknown_subsystem_type_lists_known_ones():
    text = VALID.replace("type: flexible_link", "type: flexible_lnk")
    assert errors(text) == [f"{at(text, 'flexible_lnk')}: subsystems.link.type names an unknown subsystem type "
                            "'flexible_lnk'; did you mean 'flexible_link'? (known types: base, end_effector, "
                            "flexible_link, revolute_joint, rigid_body)"]


def test_connection_naming_a_missing_subsystem():
    text = VALID.replace("[link.T, tip.B]", "[link.T, tpi.B]")
    assert errors(text) == [f"{at(text, 'tpi.B')}: connections[1][1] names no subsystem 'tpi'; did you mean "
                            "'tip'? (subsystems: base, link, tip)"]


def test_connection_naming_a_missing_port_lists_the_ports():
    text = VALID.replace("[link.T, tip.B]", "[link.X, tip.B]")
    assert errors(text) == [f"{at(text, 'link.X')}: connections[1][0] 'link' (flexible_link) has no port 'X' "
                            "(its ports: B (base), T (tip))"]


def test_connection_reversed():
    text = VALID.replace("[link.T, tip.B]", "[link.B, tip.B]")
    (line,) = errors(text)
    assert line.startswith(f"{at(text, 'link.B', 1)}: connections[1][0] link.B is a base port")


def test_connection_not_a_pair():
    text = VALID.replace("[link.T, tip.B]", "[link.T]")
    assert errors(text) == [f"{at(text, '[link.T]')}: connections[1] must be a pair [upstream.PORT, "
                            "downstream.PORT], e.g. [base.T, link.B] (got a list of 1)"]


def test_port_connected_twice():
    text = VALID.replace("  - [link.T, tip.B]", "  - [link.T, tip.B]\n  - [base.T, tip.B]")
    lines = errors(text)
    assert f"{at(text, 'base.T', 1)}: connections[2][0] connects port base.T a second time (already connected " \
           "by connections[0] at line 19); a port takes one connection" in lines
    assert f"{at(text, 'tip.B', 1)}: connections[2][1] connects port tip.B a second time (already connected " \
           "by connections[1] at line 20); a port takes one connection" in lines


def test_end_effector_not_at_a_leaf():
    text = VALID.replace("  tip:\n", "  link2: {type: flexible_link, rho: 1, EI: 1, length: 1}\n  tip:\n")
    text = text.replace("  - [link.T, tip.B]", "  - [link.T, tip.B]\n  - [tip.T, link2.B]")
    assert errors(text) == [f"{at(text, 'tip.T')}: connections[2][0] 'tip' is an end_effector, which must be a "
                            "leaf: nothing can be connected downstream of it (its ports: B (base))"]


def test_base_must_be_the_root():
    text = VALID.replace("  - [link.T, tip.B]", "  - [link.T, base.B]")
    text = text.replace("  tip:\n    type: end_effector\n    lambda_f: 1.0\n    lambda_m: 1.0\n", "")
    (line,) = errors(text)
    assert line.startswith(f"{at(text, 'base.B')}: connections[1][1] 'base' is a base, which must be the root")


def test_task_end_effector_naming_a_non_end_effector():
    text = VALID + "task:\n  end_effector: link\n"
    assert errors(text) == [f"{at(text, 'link', text.count('link') - 1)}: task.end_effector 'link' is a "
                            "flexible_link, not an end_effector (end effectors: tip)"]


def test_task_end_effector_naming_nothing():
    text = VALID + "task:\n  end_effector: tpi\n"
    assert errors(text) == [f"{at(text, 'tpi')}: task.end_effector names no subsystem 'tpi'; did you mean "
                            "'tip'? (end effectors: tip)"]


def test_task_end_effector_defaults_to_the_only_one():
    assert load_robot_text(VALID, "x.yaml").task.end_effector == "tip"


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_robot(tmp_path / "nope.yaml")
    assert str(info.value).startswith(f"{tmp_path / 'nope.yaml'}: no such file")


def test_empty_file(tmp_path):
    (tmp_path / "e.yaml").write_text("# nothing\n")
    with pytest.raises(ConfigError, match="the file is empty"):
        load_robot(tmp_path / "e.yaml")


def test_document_not_a_mapping():
    assert errors("- 1\n- 2\n") == ["x.yaml:1:1: a robot file must be a mapping of keys (schema_version, "
                                    "name, ...) (got a list)"]


def test_unknown_schema_version():
    text = VALID.replace("schema_version: 1", "schema_version: 2")
    assert errors(text) == [f"{at(text, '2')}: schema_version must be 1, the only version this vdcgraph "
                            "reads (got 2)"]


def test_invalid_subsystem_name():
    text = VALID.replace("  tip:", "  tip.x:").replace("tip.B", "tip.x.B")
    (line,) = errors(text)
    assert line.startswith(f"{at(text, 'tip.x:')}: subsystems.tip.x is not a valid subsystem name")


def test_several_independent_errors_are_reported_together_in_source_order():
    text = (VALID.replace("EI: 500", "EI: -3").replace("lambda_f: 1.0", "lambda_f: yes")
            .replace("dt: 1e-3", "dt: 0"))
    with pytest.raises(ConfigErrors) as info:
        load_robot_text(text, "x.yaml")
    assert [e.path for e in info.value.errors] == ["subsystems.link.EI", "subsystems.tip.lambda_f",
                                                   "simulation.dt"]
    assert str(info.value).splitlines() == [str(e) for e in info.value.errors]
    assert isinstance(info.value, ValueError)


def test_base_gains_follow_the_actuation():
    text = VALID.replace("    k_fB: 10.0\n", "    actuation: pivot\n    k_fB: 10.0\n")
    assert errors(text) == [f"{at(text, '10.0')}: subsystems.base.k_fB has no meaning for actuation 'pivot' "
                            "(it takes k_mB); remove it"]
    text = VALID.replace("    k_fB: 10.0\n", "")
    assert errors(text) == [f"{at(text, 'type: base')}: subsystems.base is missing the required key 'k_fB' "
                            "(needed for actuation 'free')"]
    pivot = load_robot_text(VALID.replace("    k_fB: 10.0\n", "    actuation: pivot\n"), "x.yaml")
    assert pivot.subsystem("base").params.k_fB is None and pivot.subsystem("base").params.k_mB == 10.0


def test_merge_keys_share_parameters():
    text = VALID.replace("  link:\n    type: flexible_link\n",
                         "  link: &beam\n    type: flexible_link\n")
    text = text.replace("  tip:\n", "  link2:\n    <<: *beam\n    length: 0.5\n  tip:\n")
    text = text.replace("[link.T, tip.B]", "[link.T, link2.B]\n  - [link2.T, tip.B]")
    m = load_robot_text(text, "x.yaml")
    assert m.subsystem("link2").params.EI == 500 and m.subsystem("link2").params.length == 0.5
