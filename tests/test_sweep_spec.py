"""The sweep file (wbimp_drake/studies/sweep/spec.py): its schema and its one-line errors."""

import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.studies.sweep import SweepConfig, load_sweep_config, plan_sweep


@pytest.mark.parametrize(
    "text, message",
    [
        ("bogus: 1\n", "unknown sweep key 'bogus'"),
        ("variants: [[a]]\n",
         r"variant 'variant_0' \(variants\[0\]\): each entry must be key.path=value, got 'a'"),
        ("variants: [[a]]\nlabels: [first]\n",
         r"variant 'first' \(variants\[0\]\): each entry must be key.path=value, got 'a'"),
        ("variants: []\n", "variants must list at least one variant"),
        ("variants: [[], []]\nlabels: [a]\n", "labels: 1 labels for 2 variants"),
        ("variants: [[], []]\nlabels: [a, a]\n", "labels: 'a' names more than one variant"),
        ("variants: [[], []]\nlabels: [a, ' ']\n", "labels: a label must not be empty"),
        ("model: r2d2\n", "model must be one of justin, linear3dof, got 'r2d2'"),
        ('variants: [["impedance.stiffness=[1"]]\n', "impedance.stiffness: not a YAML value"),
        # A variant written as a string instead of a list of strings.
        ('variants: ["impedance.stiffness=[1.0]"]\n',
         r"variant 'variant_0' \(variants\[0\]\): a variant is a list of key.path=value "
         r"overrides, got the string 'impedance.stiffness=\[1.0\]'; write it as "
         r"\['impedance.stiffness=\[1.0\]'\]"),
        ('variants: [[], "k=v"]\nlabels: [base, other]\n',
         r"variant 'other' \(variants\[1\]\): a variant is a list of key.path=value overrides, "
         r"got the string 'k=v'"),
        ("variants: [[1, 2]]\n", r"\(variants\[0\]\): each entry must be a string, got 1"),
        ('variants: [["a=1"], 3]\n',
         r"'variant_1' \(variants\[1\]\) must be a list of strings, got 3"),
        ('variants: "abc"\n', "variants must be a list of variants"),
        ('overrides: "a=1"\n', "overrides must be a list of strings, got 'a=1'"),
        ("labels: abc\n", "labels must be a list of strings, got 'abc'"),
    ],
)
def test_bad_sweep_files_fail_in_one_line(tmp_path, text, message):
    path = tmp_path / "sweep.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as error:
        plan_sweep(load_sweep_config(path))
    assert "\n" not in str(error.value)


def test_a_sweep_file_that_is_not_yaml_fails_in_one_line(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text("variants: [[a\n")
    with pytest.raises(ConfigError, match="not valid YAML") as error:
        load_sweep_config(path)
    assert "\n" not in str(error.value)


def test_model_and_a_scenario_file_exclude_each_other(tmp_path):
    # The scenario file names its base; a model: beside it would be ignored.
    (tmp_path / "base.yaml").write_text("extends: linear3dof\n")
    path = tmp_path / "sweep.yaml"
    path.write_text("model: justin\nscenario: base.yaml\n")
    with pytest.raises(ConfigError, match=r"model: 'justin' and scenario: 'base.yaml' exclude "
                       r"each other: the scenario file names its own base \(extends:\)"):
        load_sweep_config(path)
    path.write_text("scenario: base.yaml\n")
    config = load_sweep_config(path)
    assert config.scenario == str((tmp_path / "base.yaml").resolve())


def test_labels_default_to_the_variant_index():
    assert SweepConfig(variants=[[], [], []]).variant_labels() == [
        "variant_0", "variant_1", "variant_2"]
    assert SweepConfig(variants=[[]], labels=["k"]).variant_labels() == ["k"]


def test_polemap_refuses_a_model_beside_the_files_base(tmp_path, capsys):
    from wbimp_drake import cli

    scenario = tmp_path / "justin_map.yaml"
    scenario.write_text("extends: justin\n")
    out = tmp_path / "out"
    assert cli.main(["polemap", str(scenario), "--model", "linear3dof", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        f"wbimp polemap: error: --model 'linear3dof' and extends: 'justin' of {str(scenario)!r} "
        "exclude each other (the file's chain names its base); drop --model\n"
    )
    assert not out.exists()
