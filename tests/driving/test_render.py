"""Pictures of a driving episode (plugins/qlap_driving/render.py)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from qlap_cli import assemble, runner
from qlap_cli.errors import MissingExtraError, QlapError
from qlap_cli.scenario import parse_scenario
from qlap_driving import render
from qlap_driving.domain import DrivingDomain

pytestmark = pytest.mark.driving

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios" / "driving"


@pytest.fixture(scope="module")
def episode():
    """A pHRI episode of scenario C cut to 120 steps and two corrections."""
    raw = yaml.safe_load((SCENARIOS / "c.yaml").read_text(encoding="utf-8"))
    raw["episode"] = {"steps": 120, "windows": [[45, 55], [85, 95]]}
    scn = parse_scenario(raw)
    domain = DrivingDomain.from_scenario(scn)
    return domain, runner.run(scn, domain, assemble.updater("phri"), None)


def _count(pixels: np.ndarray, hex_color: str, tolerance: int = 0) -> int:
    rgb = np.array([int(hex_color[i : i + 2], 16) for i in (1, 3, 5)])
    return int((np.abs(pixels[..., :3].astype(int) - rgb).max(axis=-1) <= tolerance).sum())


def test_png_of_the_whole_episode(episode, tmp_path):
    domain, result = episode
    out = tmp_path / "ep.png"
    out.write_text("an older picture")  # replaced, not appended to
    render.render_episode(domain, result, out)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert 20_000 < len(data) < 3_000_000
    with Image.open(out) as im:
        assert im.width >= 1200 and 300 <= im.height <= im.width
        pixels = np.asarray(im.convert("RGB"))
    assert _count(pixels, render.ROBOT) > 100  # the counterfactual segments
    assert _count(pixels, render.PATH, tolerance=40) > 300  # the driven path
    assert _count(pixels, render.CONE) > 200
    assert _count(pixels, render.ROAD) > pixels.shape[0] * pixels.shape[1] // 10
    assert [p.name for p in tmp_path.iterdir()] == ["ep.png"]  # no temporary file left


def test_gif_follows_the_car(episode, tmp_path):
    pytest.importorskip("highway_env")
    domain, result = episode
    out = tmp_path / "ep.gif"
    render.render_episode(domain, result, out)
    assert out.stat().st_size < 10_000_000
    with Image.open(out) as im:
        # 120 steps every 4th, plus each step of the two 11-state corrections, plus the end.
        assert im.n_frames > 30
        assert im.size == (800, 200 + render.GIF_CAPTION_PX)
        im.seek(im.n_frames // 2)
        assert np.asarray(im.convert("RGB")).mean() > 40
    assert [p.name for p in tmp_path.iterdir()] == ["ep.gif"]


def test_gif_without_highway_env_names_the_extra(episode, tmp_path, monkeypatch):
    domain, result = episode
    for name in [m for m in sys.modules if m.split(".")[0] == "highway_env"] + ["highway_env"]:
        monkeypatch.setitem(sys.modules, name, None)  # as if not installed
    monkeypatch.delitem(sys.modules, "qlap_driving.env", raising=False)
    with pytest.raises(MissingExtraError, match=r"highway-env.*\[driving\]"):
        render.render_episode(domain, result, tmp_path / "ep.gif")
    assert list(tmp_path.iterdir()) == []


def test_bad_paths_are_one_line_errors(episode, tmp_path):
    domain, result = episode
    with pytest.raises(QlapError, match="the folder .* does not exist") as err:
        render.render_episode(domain, result, tmp_path / "missing" / "ep.png")
    assert "\n" not in str(err.value)
    with pytest.raises(QlapError, match="must end in .png or .gif"):
        render.render_episode(domain, result, tmp_path / "ep.jpg")


def test_ghosts_line_up_with_the_window_states(episode):
    _, result = episode
    ep = result.episode
    ghosts = render._ghosts(result.scenario.episode.windows, ep.robot_segments)
    assert sorted(ghosts) == [*range(44, 55), *range(84, 95)]
    # The first state of a window is the state after step a - 1, where both cars still agree.
    assert ghosts[44] == render._state(ep.records[43])


def test_importing_the_plugin_does_not_import_highway_env():
    code = (
        "import sys, qlap_driving, qlap_driving.domain, qlap_driving.render; "
        "print(sorted({'highway_env', 'gymnasium', 'pygame', 'matplotlib'} & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
