"""The notebook-style example (python/examples/cannon.py) runs, learns, and writes its
figure (item 7)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "cannon.py"


def test_the_cannon_example_learns_and_writes_its_figure(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("cannon_example", EXAMPLE)
    assert spec is not None and spec.loader is not None
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    curve = example.main(tmp_path, shots=400, seed=2)
    assert curve["test_cost"][-1] < 0.5 * curve["test_cost"][0]  # it learned
    png = (tmp_path / "cannon.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 1000
    assert (tmp_path / "cannon.csv").read_text().startswith("shots,test_cost,optimum")
    # Without matplotlib the example rasterises the figure itself; both ways give a PNG.
    example.plot_png(curve, tmp_path / "raw.png")
    assert (tmp_path / "raw.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
