"""``--ros-args`` command-line parsing, as rcl arguments.c does it.

Everything outside ``--ros-args ... [--]`` sections is left for the program (``user_args``).
Inside: ``-p|--param [node:]name:=value``, ``--params-file FILE``,
``-r|--remap [node:]from:=to`` (``__node``/``__name``/``__ns`` rename the node),
``-e|--enclave NAME``, ``--log-level [logger:=]LEVEL``, ``--log-file-name NAME``,
``--log-config-file FILE`` and rcl's ``--enable-/--disable-{stdout,rosout,external-lib}-logs``
switches (the last of a pair wins, as rcl's ``_rcl_parse_disabling_flag`` sets one flag).
"""

import re
from dataclasses import dataclass, field
from typing import Sequence

from .errors import ArgumentError
from .names import RemapRule

__all__ = ["ParamRule", "RosArguments", "parse_ros_args"]

#: rcl's on/off logging switches (``--enable-X`` / ``--disable-X``), by suffix.
_LOG_SWITCHES = ("stdout-logs", "rosout-logs", "external-lib-logs")
#: rcl lexer (lexer.c): a token starts with a letter or '_' and goes on with [A-Za-z0-9_].
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class ParamRule:
    """One source of parameter overrides, in command-line order: a ``-p`` rule (``name`` and
    ``value`` text, ``node`` or None for ``/**``) or a ``--params-file`` (``file``)."""

    name: str = ""
    value: str = ""
    node: str | None = None
    file: str | None = None


@dataclass
class RosArguments:
    params: list[ParamRule] = field(default_factory=list)
    remaps: list[RemapRule] = field(default_factory=list)
    enclave: str | None = None
    log_levels: dict[str, str] = field(default_factory=dict)
    user_args: list[str] = field(default_factory=list)
    #: ``--log-file-name NAME``: the external log file's name prefix (rcl keeps the last one).
    log_file_name: str | None = None
    #: ``--log-config-file FILE`` (the last one).
    log_config_file: str | None = None
    #: ``--disable-<suffix>`` seen last for ``stdout-logs``/``rosout-logs``/``external-lib-logs``
    #: (True: disabled); a suffix never given is absent.
    log_disabled: dict[str, bool] = field(default_factory=dict)

    @property
    def rosout_enabled(self) -> bool:
        """False after ``--disable-rosout-logs`` (unless a later ``--enable-rosout-logs``)."""
        return not self.log_disabled.get("rosout-logs", False)

    def node_name(self, default: str) -> str:
        """The node's name after ``-r __node:=`` (first matching rule wins, as in rcl)."""
        return self._node_rule(("__node", "__name"), default, default)

    def namespace(self, node_name: str, default: str) -> str:
        return self._node_rule(("__ns",), node_name, default)

    def _node_rule(self, keys: tuple[str, ...], node_name: str, default: str) -> str:
        for rule in self.remaps:
            if rule.from_ in keys and (rule.node is None or rule.node == node_name):
                return rule.to
        return default


def _split_assignment(text: str, flag: str) -> tuple[str | None, str, str]:
    """``[node:]lhs:=rhs`` -> (node, lhs, rhs)."""
    if ":=" not in text:
        raise ArgumentError(f"{flag} expects [node:]name:=value, got {text!r}")
    lhs, rhs = text.split(":=", 1)
    node = None
    if ":" in lhs:
        node, lhs = lhs.split(":", 1)
        if not node:
            raise ArgumentError(f"{flag} {text!r}: empty node name before ':'")
    if not lhs:
        raise ArgumentError(f"{flag} {text!r}: empty name before ':='")
    return node, lhs, rhs


def _log_switch(arg: str) -> tuple[str, bool] | None:
    """``--enable-rosout-logs`` -> ("rosout-logs", False); ``--disable-...`` -> (..., True)."""
    for prefix, disabled in (("--enable-", False), ("--disable-", True)):
        if arg.startswith(prefix) and arg[len(prefix) :] in _LOG_SWITCHES:
            return arg[len(prefix) :], disabled
    return None


def _check_param_rule(flag: str, text: str) -> None:
    """Refuse a ``-p`` rule rcl's ``_rcl_parse_param_rule`` refuses (arguments.c): a node prefix
    is one lexer token followed by ':'; anything else before a ':' (``/ns/node``, ``ns/node``,
    ``a.b``, ``*``) is read as part of the parameter name, which then fails at the ':'."""
    lhs = text.split(":=", 1)[0]
    if ":" not in lhs:
        return
    prefix = lhs.split(":", 1)[0]
    if _TOKEN.fullmatch(prefix) and prefix not in ("__node", "__ns"):
        return
    if prefix.startswith("*"):  # _rcl_parse_param_name_token
        wild = "**" if prefix.startswith("**") else "*"
        error = f"Wildcard '{wild}' is not implemented"
    elif re.fullmatch(r"[A-Za-z_/][A-Za-z0-9_/]*(\.[A-Za-z_/][A-Za-z0-9_/]*)*", prefix) and not (
        prefix.startswith(("__node", "__ns"))
    ):
        # tokens and '/' are read as the parameter name; then a ':' where a '.' or ':=' must
        # be (lexer.h: RCL_LEXEME_DOT = 22, RCL_LEXEME_COLON = 5)
        error = f"Expected lexeme type 22, got 5 at index {len(prefix)}"
    else:
        error = "Expecting token or wildcard"
    raise ArgumentError(f"Couldn't parse parameter override rule: '{flag} {text}'. Error: {error}")


def parse_ros_args(argv: Sequence[str] | None) -> RosArguments:
    """Parse a full ``sys.argv``-like list (``argv[0]`` is kept in ``user_args``).

    Raises:
        ArgumentError: a flag without its value, a malformed rule, or an unknown ROS argument
            (rclpy refuses those too).
    """
    out = RosArguments()
    if not argv:
        return out
    args = list(argv)
    in_ros = False
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == "--ros-args":
            in_ros = True
            i += 1
            continue
        if not in_ros:
            out.user_args.append(arg)
            i += 1
            continue
        if arg == "--":
            in_ros = False
            i += 1
            continue

        def value(i: int = i, arg: str = arg) -> str:
            if i + 1 >= len(args) or args[i + 1] in ("--", "--ros-args"):
                raise ArgumentError(f"ROS argument {arg} expects a value")
            return args[i + 1]

        if arg in ("-p", "--param"):
            _check_param_rule(arg, value())
            node, name, text = _split_assignment(value(), arg)
            out.params.append(ParamRule(name=name, value=text, node=node))
            i += 2
        elif arg == "--params-file":
            out.params.append(ParamRule(file=value()))
            i += 2
        elif arg in ("-r", "--remap"):
            node, from_, to = _split_assignment(value(), arg)
            out.remaps.append(RemapRule(from_=from_, to=to, node=node))
            i += 2
        elif arg in ("-e", "--enclave"):
            out.enclave = value()
            i += 2
        elif arg == "--log-level":
            text = value()
            if ":=" in text:
                logger, level = text.split(":=", 1)
            else:
                logger, level = "", text
            out.log_levels[logger] = level.upper()
            i += 2
        elif arg == "--log-file-name":  # RCL_EXTERNAL_LOG_FILE_NAME_PREFIX, any string
            out.log_file_name = value()
            i += 2
        elif arg == "--log-config-file":
            out.log_config_file = value()
            i += 2
        elif (switch := _log_switch(arg)) is not None:
            out.log_disabled[switch[0]] = switch[1]
            i += 1
        else:
            raise ArgumentError(f"unknown ROS argument {arg!r} (after --ros-args)")
    return out
