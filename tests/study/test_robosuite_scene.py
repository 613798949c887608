"""The robosuite arm in the play window: a real frame from MuJoCo's offscreen renderer."""

import numpy as np
import pytest
from typer.testing import CliRunner

pytestmark = pytest.mark.robot
pygame = pytest.importorskip("pygame")
pytest.importorskip("robosuite")


def test_the_front_camera_frame_reaches_the_window(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    from qlap_cli import assemble
    from qlap_study.scenes import robosuite as robosuite_scene
    from qlap_study.scenes.robosuite import RobosuiteScene

    scn = assemble.scenario("robosuite/two_block")
    dom = assemble.domain(scn)
    world = dom.reset(scn.seed)
    pygame.display.init()
    pygame.font.init()
    try:
        surface = pygame.Surface((720, 720))
        scene = RobosuiteScene(dom, scn)
        try:
            scene.paint(surface, world, None)
        finally:
            scene.close()
        assert scene.frames == 1
        # The next scene of the same model reuses the rendering child instead of starting one.
        again = RobosuiteScene(dom, scn)
        assert again.process is scene.process
        again.close()
        robosuite_scene.shutdown()
        assert not scene.process.is_alive()
        pixels = pygame.surfarray.array3d(surface)[:, :540]
        # A rendered table scene, not a blank: many distinct colours, the white table top.
        assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 1000
        assert (pixels.min(axis=2) > 200).mean() > 0.05
    finally:
        pygame.quit()


def test_robosuite_controls_are_three_numbers_in_a_script(tmp_path):
    from qlap_cli.cli import app

    script = tmp_path / "s.jsonl"
    script.write_text('{"step": 5, "control": [0.0, 0.1]}\n')
    result = CliRunner().invoke(
        app, ["play", "robosuite/two_block", "--input", f"script:{script}", "--headless"]
    )
    assert result.exit_code == 1
    assert '"control" has 2 numbers; this domain takes 3' in result.stderr
