"""Scenarios from Python: the presets, files and text the CLI reads, and
bad keys and values refused with the CLI's own message."""

import pytest

import biofilm_ib as bf
from conftest import run_cli


def test_presets_are_the_clis(cli):
    out = run_cli(cli, "presets").stdout
    names = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert bf.presets() == names
    assert len(names) >= 14


@pytest.mark.parametrize(
    "key,value,cli_value",
    [
        ("links.bogus", 1, "1"),  # unknown key
        ("time.dt_s", -1.0, "-1.0"),  # out of range
        ("links.stiffness_dyn_per_cm2", "stiff", "stiff"),  # wrong type
        ("motility.chemotaxis", "sometimes", "sometimes"),  # not a choice
    ],
)
def test_bad_keys_and_values_raise_the_clis_message(cli, key, value, cli_value):
    sc = bf.Scenario.from_preset("fig2-motile-strong")
    with pytest.raises(bf.ScenarioError) as err:
        sc.set(key, value)
    r = run_cli(cli, "show", "fig2-motile-strong", "--set", f"{key}={cli_value}", check=False)
    assert r.returncode == 2
    assert r.stderr.strip() == f"error: {err.value}".strip()
    assert key.split(".")[-1] in str(err.value)
    # the scenario is unchanged by a refused set
    assert sc.sets == []


def test_set_chains_and_reads_back(cli):
    sc = (
        bf.Scenario.from_preset("fig2-motile-strong")
        .set("links.stiffness_dyn_per_cm2", 10.0)
        .set("motility.swimming", False)
        .set("domain.nx", 64)
    )
    assert sc["links.stiffness_dyn_per_cm2"] == 10.0
    assert sc["motility.swimming"] is False
    assert sc["domain.nx"] == 64
    shown = run_cli(
        cli, "show", "fig2-motile-strong",
        "--set", "links.stiffness_dyn_per_cm2=10.0",
        "--set", "motility.swimming=false",
        "--set", "domain.nx=64",
    ).stdout
    assert sc.to_toml() == shown


def test_from_toml_reads_files_and_text(tmp_path, cli):
    text = run_cli(cli, "show", "lone-swimmer").stdout
    path = tmp_path / "s.toml"
    path.write_text(text)
    a = bf.Scenario.from_toml(path)
    b = bf.Scenario.from_toml(text)
    assert a.to_toml() == b.to_toml() == text
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    with pytest.raises(bf.ScenarioError, match="sets no key"):
        bf.Scenario.from_toml(empty)
    with pytest.raises(bf.ScenarioError, match="unknown preset"):
        bf.Scenario.from_preset("fig99")


def test_numpy_numbers_are_values_like_pythons():
    import numpy as np

    a = bf.Scenario.from_preset("lone-swimmer").set("domain.nx", np.int64(64)).set(
        "time.dt_s", np.float32(2.5e-6)
    )
    b = bf.Scenario.from_preset("lone-swimmer").set("domain.nx", 64).set(
        "time.dt_s", float(np.float32(2.5e-6))
    )
    assert a.to_toml() == b.to_toml()
    with pytest.raises(ValueError, match="bool, int, float, str"):
        bf.Scenario.from_preset("lone-swimmer").set("domain.nx", {"a": 1})


def test_a_sweep_file_reads_into_a_dict():
    from conftest import ROOT

    spec = bf.load_sweep(ROOT / "sweeps" / "links-x-motility.toml")
    assert spec["base"] == "fig2-motile-strong"
    assert [p["key"] for p in spec["parameter"]] == [
        "links.stiffness_dyn_per_cm2",
        "motility.swimming",
    ]


def test_a_simulation_takes_a_preset_name_or_a_file(tmp_path, cli):
    path = tmp_path / "s.toml"
    path.write_text(run_cli(cli, "show", "lone-swimmer").stdout)
    a = bf.Simulation("lone-swimmer")
    b = bf.Simulation(path)
    assert a.scenario_toml == b.scenario_toml
    with pytest.raises(bf.ScenarioError, match="unknown preset"):
        bf.Simulation("lone-swimer")
