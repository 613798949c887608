"""`qlap` starts light: importing the command line loads no command module and no plugin, and
`qlap --help` lists qlap's commands from summaries that stay equal to their docstrings."""

import importlib
import inspect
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
