"""rnn-compose's command line (node_suite.compose): global and per-node --ros-args, and one
clear error line for a command line it cannot run."""

from __future__ import annotations

import pytest

from node_suite import compose


def test_arguments_before_the_first_node_are_global_and_after_a_node_its_own() -> None:
    common, specs = compose.parse_command_line(
        ["--ros-args", "-p", "lockstep:=true",
         "--node", "rnn_controller",
         "--node", "plant_sim", "--ros-args", "-p", "match_timeout:=120.0",
         "--node", "trajectory_publisher"]
    )  # fmt: skip
    assert common == ["--ros-args", "-p", "lockstep:=true"]
    assert [(s.name, s.target, s.args) for s in specs] == [
        ("rnn_controller", compose.NODES["rnn_controller"], []),
        ("plant_sim", compose.NODES["plant_sim"], ["--ros-args", "-p", "match_timeout:=120.0"]),
        ("trajectory_publisher", compose.NODES["trajectory_publisher"], []),
    ]


def test_a_node_class_can_be_named_by_module_and_class() -> None:
    _, specs = compose.parse_command_line(["--node", "plant_sim.node:PlantSimNode"])
    assert specs[0].name == "PlantSimNode" and specs[0].target == "plant_sim.node:PlantSimNode"
    from plant_sim.node import PlantSimNode

    assert specs[0].load() is PlantSimNode


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--ros-args", "-p", "x:=1"], "no --node given"),
        (["--node"], "--node needs a node name"),
        (["--node", "--ros-args"], "--node needs a node name"),
        (["--node", "plant"], "unknown node 'plant'"),
        (["--node", "plant_sim", "-p", "x:=1"], "--node plant_sim: unexpected '-p'"),
        (["stray", "--node", "plant_sim"], "unexpected 'stray'"),
    ],
)
def test_a_bad_command_line_is_one_error_line_and_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert compose.main(["rnn-compose", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"rnn-compose: error: {message}"), err


def test_a_class_that_does_not_load_is_an_error_before_any_dds(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert compose.main(["rnn-compose", "--node", "no_such_module:Node"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("rnn-compose: error: --node Node: cannot load no_such_module:Node")


def test_help_lists_the_nodes(capsys: pytest.CaptureFixture[str]) -> None:
    assert compose.main(["rnn-compose", "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: rnn-compose") and all(n in out for n in compose.NODES)
