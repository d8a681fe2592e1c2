"""`metaprim.tune` (issue 27.7): the Rust side owns the plan and the choice, Python maps the
studies. The same space, trials and seeds give the same `tuned.json` and `trials.csv`, byte
for byte, with `metaprim tune` (the command line, in process), `backend="local"` and
`backend="ray"` on a local two-CPU Ray cluster (skipped, saying so, if Ray is not installed:
`pip install "./python[ray]"`)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any, Dict, Iterator

import pytest

import metaprim

#: A small tune: 3 trials of the cannon's CrKR on 2 seeds of 300 shots.
SMALL: Dict[str, Any] = dict(trials=3, tune_seeds=(21, 22), seed=5, shots=300)


def cli_tune(out: Path) -> None:
    metaprim.cli(
        ["tune", "cannon", "--algo", "crkr", "--trials", "3", "--tune-seeds", "21..22",
         "--seed", "5", "--out", str(out), "--", "--shots", "300"]
    )


def same_files(a: Path, b: Path) -> None:
    for f in ("tuned.json", "trials.csv"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f


@pytest.fixture(scope="module")
def by_cli(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tune") / "cli"
    cli_tune(out)
    return out


def test_local_backend_equals_the_command_line(by_cli: Path, tmp_path: Path) -> None:
    tuned = metaprim.tune("cannon", "crkr", out=tmp_path / "local", **SMALL)
    same_files(by_cli, tmp_path / "local")
    assert tuned == json.loads((by_cli / "tuned.json").read_text())
    assert tuned["complete"] is True
    # Every CrKR option as the best trial's summary.json records it; the searched ones by flag.
    assert {"lambda", "exploration-scale", "capacity"} <= set(tuned["settings"])
    assert tuned["settings"]["lambda"]["source"] == "flag"
    assert tuned["settings"]["exploration-scale"]["source"] == "flag"
    assert tuned["budget"] == {"shots": 300, "runs": 1}
    # Done: a second call is refused without force, and runs again with it.
    with pytest.raises(metaprim.errors.MetaprimError, match="--force"):
        metaprim.tune("cannon", "crkr", out=tmp_path / "local", **SMALL)
    again = metaprim.tune("cannon", "crkr", out=tmp_path / "local", force=True, workers=1, **SMALL)
    assert again == tuned


def test_bad_options_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(metaprim.errors.ConfigError, match="backend"):
        metaprim.tune("cannon", "crkr", out=tmp_path / "x", backend="spark", **SMALL)
    with pytest.raises(metaprim.errors.ConfigError, match="searched"):
        metaprim.tune("cannon", "crkr", out=tmp_path / "x", lam=1.0, **SMALL)
    space = tmp_path / "space.json"
    space.write_text('{"options": {"lambda": {"low": 1, "high": 0.5}}}')
    with pytest.raises(metaprim.errors.ConfigError, match="above high"):
        metaprim.tune("cannon", "crkr", out=tmp_path / "x", space=space, **SMALL)
    assert not (tmp_path / "x").exists()


@pytest.fixture()
def ray_cluster() -> Iterator[Any]:
    if importlib.util.find_spec("ray") is None:
        pytest.skip('ray is not installed: pip install "./python[ray]" runs this test')
    import ray  # type: ignore[import-not-found,unused-ignore]

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


def test_ray_backend_equals_the_command_line(by_cli: Path, tmp_path: Path, ray_cluster: Any) -> None:
    assert ray_cluster.cluster_resources().get("CPU") == 2
    tuned = metaprim.tune("cannon", "crkr", out=tmp_path / "ray", backend="ray", **SMALL)
    same_files(by_cli, tmp_path / "ray")
    assert tuned["settings"] == json.loads((by_cli / "tuned.json").read_text())["settings"]
    # Every (trial, seed) study ran as a Ray task into the shared directory.
    assert len(list((tmp_path / "ray" / "trials").glob("*/*/summary.json"))) == 6
