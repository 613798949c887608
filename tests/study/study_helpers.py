"""Scripts and short scenarios for the person-in-the-loop tests."""

import json
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]


def short_scenario(tmp_path: Path, source: str = "c", steps: int = 120, name: str | None = None):
    """A built-in driving scenario cut to ``steps`` steps (copied, so the copy is the path)."""
    raw = yaml.safe_load((ROOT / "scenarios" / "driving" / f"{source}.yaml").read_text())
    raw["episode"] = {"steps": steps, "windows": [[20, 25]]}
    if name:
        raw["name"] = name
    path = tmp_path / f"{name or source}-short.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def write_script(path: Path, corrections, words=(), rate: float = 1.0) -> Path:
    """A script steering left then right in each ``(start, end)`` correction, plus
    ``(step, text)`` words."""
    lines = []
    for a, b in corrections:
        middle = (a + b) // 2
        for k in range(a, b + 1):
            lines.append({"step": k, "control": [0.0, rate if k <= middle else -rate]})
    lines += [{"step": k, "say": text} for k, text in words]
    path.write_text("\n".join(json.dumps(line) for line in lines) + "\n")
    return path
