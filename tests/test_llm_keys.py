"""`qlap keys`: stored with mode 600, listed by name, never printed. Needs no litellm."""

import json
import os
import stat

from typer.testing import CliRunner

from qlap_cli.cli import app
from qlap_cli.testing import one_line_error

runner = CliRunner()
DUMMY_KEY = "sk-test-0123456789abcdefDUMMY"


def test_keys_are_stored_with_mode_600_and_never_printed(tmp_path):
    result = runner.invoke(app, ["keys", "set", "openai"], input=f"{DUMMY_KEY}\n")
    assert result.exit_code == 0, result.output
    path = tmp_path / "qlap-user" / "keys.json"
    assert json.loads(path.read_text()) == {"openai": DUMMY_KEY}
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert runner.invoke(app, ["keys", "path"]).stdout.strip() == str(path)
    listed = runner.invoke(app, ["keys", "list"])
    assert listed.stdout.split() == ["openai"]
    runner.invoke(app, ["keys", "set", "anthropic", "--value", "other-secret-value"])
    assert runner.invoke(app, ["keys", "list"]).stdout.split() == ["anthropic", "openai"]
    for output in (result.output, listed.output):
        assert DUMMY_KEY not in output


def test_an_empty_key_is_refused(tmp_path):
    result = runner.invoke(app, ["keys", "set", "openai", "--value", "  "])
    assert one_line_error(result).endswith("the key is empty; paste the key at the prompt")


def test_a_corrupt_keys_file_is_a_one_line_error(tmp_path):
    path = tmp_path / "qlap-user" / "keys.json"
    path.parent.mkdir(parents=True)
    path.write_text("{not json")
    line = one_line_error(runner.invoke(app, ["keys", "list"]))
    assert str(path) in line and "delete it" in line
