"""`qlap` starts light: importing the command line loads no command module and no plugin,
`qlap --help` registers every built-in plugin without importing numpy or anything else heavy,
and it lists qlap's commands from summaries that stay equal to their docstrings."""

import importlib
import inspect
import os
import subprocess
import sys

from qlap_cli.cli import OneLineErrors


def test_every_summary_is_its_commands_first_docstring_paragraph():
    for name, lazy in OneLineErrors.lazy.items():
        module, _, attr = lazy.target.partition(":")
        doc = inspect.getdoc(getattr(importlib.import_module(module), attr))
        assert lazy.summary == " ".join(doc.split("\n\n")[0].split()), name


def test_importing_the_command_line_loads_no_command_and_no_plugin():
    code = (
        "import sys; import qlap_cli.cli\n"
        "print(sorted(m for m in sys.modules if m.startswith(('qlap_cli.cli.', 'qlap_updaters',"
        " 'qlap_driving', 'qlap_study', 'numpy'))))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "['qlap_cli.cli.common', 'qlap_cli.cli.keys']"


#: What registering the built-in plugins must not import (a rule, a person or a domain loads its
#: code when an episode first uses it).
HEAVY = ("numpy", "yaml", "scipy", "matplotlib", "litellm", "qlap_cli.runner", "qlap_cli.sweep")


def test_help_registers_the_builtin_plugins_without_importing_anything_heavy():
    code = (
        "import sys; sys.argv = ['qlap', '--help']\n"
        "from qlap_cli import plugins\n"
        "from qlap_cli.cli import main\n"
        "try:\n    main()\nexcept SystemExit:\n    pass\n"
        "print(len(plugins.updaters().names()), len(plugins.humans().names()))\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    )
    # Only the built-ins: an installed third-party plugin may import what it likes.
    env = {**os.environ, "QLAP_LOAD_PLUGINS": ""}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    *_, registered, heavy = done.stdout.strip().splitlines()
    assert (registered, heavy) == ("9 9", "[]")


def test_help_lists_qlap_s_commands_then_the_plugins():
    done = subprocess.run(
        [sys.executable, "-c", "from qlap_cli.cli import main; main()", "--help"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    listed = [line.split()[1] for line in done.stdout.splitlines() if line.startswith("│ ")]
    order = ["plugins", "scenarios", "parse", "run", "compare", "report", "keys", "play"]
    assert [n for n in listed if n in order] == order
