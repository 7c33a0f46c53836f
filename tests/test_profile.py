"""The validation profile: shipped defaults, statuses, user overrides, `railval limits`."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from railval.cli import app
from railval.errors import InputError
from railval.profile import STATUSES, load_profile

runner = CliRunner()

SYMBOLS = [
    "ΣY_max",
    "ΣY_qst",
    "(Y/Q)_max",
    "(Y/Q)_qst",
    "Q_max",
    "Q_qst",
    "ÿ*_max",
    "ÿ*_rms",
    "z̈*_max",
    "z̈*_rms",
    "ÿ+_max",
    "ÿ+_rms",
]


def test_default_profile_has_the_twelve_quantities_with_sourced_values() -> None:
    p = load_profile()
    assert [q.symbol for q in p.quantities.values()] == SYMBOLS
    assert (
        p.design.number_of_quantities.value == 12 and p.design.number_of_quantities.status == "seed"
    )
    for name, value in p.all_values().items():
        assert value.status in STATUSES, name
        assert value.source.strip(), name


def test_only_the_vertical_carbody_max_limits_are_from_the_seeds() -> None:
    p = load_profile()
    seeded = [q.id for q in p.quantities.values() if q.limit_mean.status == "seed"]
    assert seeded == ["carbody_vertical_max"]
    q = p.quantities["carbody_vertical_max"]
    assert (q.limit_mean.value, q.limit_std.value) == (0.267, 0.400)
    # the placeholders of docs/sources.md ([seed-slides] ratio)
    assert (
        p.quantities["sum_y_max"].limit_mean.value,
        p.quantities["sum_y_max"].limit_std.value,
    ) == (4.0, 6.0)
    assert all(
        p.quantities[qid].limit_std.status == "provisional" for qid in p.provisional_limits()
    )


def test_design_rules_from_the_seeds() -> None:
    d = load_profile().design
    assert (
        d.number_of_zones.value,
        d.min_sections_per_zone.value,
        d.min_signals_per_quantity.value,
    ) == (4, 3, 2)


def test_zones_contain_their_radii() -> None:
    zones = load_profile().zones
    assert zones[1].contains(float("inf")) and zones[1].contains(5000)
    assert zones[3].contains(450) and not zones[3].contains(300)
    assert zones[4].contains(-300)  # a left-hand curve


def test_user_override_sets_status_user(tmp_path: Path) -> None:
    user = tmp_path / "mine.toml"
    user.write_text(
        "[quantities.sum_y_max.limits]\n"
        "mean = { value = 5.5 }\n"
        'std = { value = 7.5, status = "user", source = "EN 14363:2016 Table X (my copy)" }\n'
    )
    p = load_profile(user)
    q = p.quantities["sum_y_max"]
    assert q.limit_mean.value == 5.5 and q.limit_mean.status == "user"
    assert q.limit_mean.source == str(user)
    assert q.limit_std.source == "EN 14363:2016 Table X (my copy)"
    assert "sum_y_max" not in p.provisional_limits()
    assert p.origin[-1] == str(user)


def test_invalid_user_profile_lists_every_problem(tmp_path: Path) -> None:
    user = tmp_path / "bad.toml"
    user.write_text(
        "[quantities.q_max.limits]\nmean = { value = -1 }\n"
        "[quantities.q_max.filter]\ncutoff_hz = { value = [20.0, 10.0] }\n"
        '[design]\nstd_ddof = { value = 1, status = "guess", source = "x" }\n'
    )
    with pytest.raises(InputError) as info:
        load_profile(user)
    problems = info.value.problems
    expected = "quantities.q_max.limits.mean: must be a positive finite number"
    assert any(p.startswith(expected) for p in problems)
    assert any(
        p.startswith("quantities.q_max.filter.cutoff_hz: a lowpass needs 1") for p in problems
    )
    assert any(p.startswith("design.std_ddof: status 'guess'") for p in problems)
    assert info.value.path == user


def test_profile_that_is_not_toml(tmp_path: Path) -> None:
    user = tmp_path / "bad.toml"
    user.write_text("this is = = not toml")
    with pytest.raises(InputError, match="not valid TOML"):
        load_profile(user)


def test_limits_command_shows_the_twelve_quantities_with_status() -> None:
    result = runner.invoke(app, ["limits"], env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    assert "…" not in result.output  # fits an 80-column terminal, nothing cut short
    for symbol in SYMBOLS:
        assert symbol in result.output
    assert "seed" in result.output and "provisional" in result.output
    assert "limits provisional for:" in result.output


def test_limits_with_user_profile_and_sources(tmp_path: Path) -> None:
    user = tmp_path / "mine.toml"
    user.write_text("[quantities.q_max.limits]\nmean = { value = 5.5 }\n")
    result = runner.invoke(
        app, ["limits", "--profile", str(user), "--sources"], env={"COLUMNS": "220"}
    )
    assert result.exit_code == 0, result.output
    assert "user" in result.output and "5.5" in result.output
    assert "quantities.q_max.limits.mean" in result.output


def test_limits_with_missing_profile_exits_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["limits", "--profile", str(tmp_path / "none.toml")])
    assert result.exit_code == 2
    assert "none.toml: profile not found" in result.output


def test_every_profile_source_names_a_document_of_docs_sources() -> None:
    """Each `source` of the shipped profile starts with the key of a document listed in
    docs/sources.md (the project stands on its own sources)."""
    import re

    root = Path(__file__).parents[1]
    listed = set(
        re.findall(r"^\| `\[([a-z0-9-]+)\]` \|", (root / "docs" / "sources.md").read_text(), re.M)
    )
    assert {"seed-slides", "seed-paper", "gensys-uic518", "railval"} <= listed
    profile = load_profile()
    for name, value in profile.all_values().items():
        keys = re.findall(r"\[([a-z0-9-]+)\]", value.source)
        assert keys and value.source.startswith(f"[{keys[0]}]"), (name, value.source)
        assert set(keys) <= listed, (name, keys)


def test_nothing_cites_a_file_outside_the_repository() -> None:
    root = Path(__file__).parents[1]
    files = [root / "README.md", *(root / "src").rglob("*"), *(root / "docs").rglob("*")]
    citing = [
        str(p.relative_to(root))
        for p in files
        if p.is_file() and p.suffix in (".py", ".md", ".toml") and "DOMAIN.md" in p.read_text()
    ]
    assert citing == []


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("min_sections_per_zone = { value = -3 }", "design.min_sections_per_zone: must be a count"),
        ("min_signals_per_quantity = { value = 0 }", "design.min_signals_per_quantity: must be a"),
        ("min_values_per_quantity = { value = 0 }", "design.min_values_per_quantity: must be a"),
        ("std_ddof = { value = 100 }", "design.std_ddof: must be 0 (population) or 1"),
        ('percentile_method = { value = "bogus" }', "no percentile method 'bogus'"),
        ('percentile_method = { value = "linaer" }', "did you mean 'linear'?"),
    ],
)
def test_nonsense_design_values_are_refused(tmp_path: Path, line: str, message: str) -> None:
    """A user profile that would switch off Method 2's design rules or break the
    processing after the simulation is refused when it is read (exit 2), not used."""
    from typer.testing import CliRunner

    from railval.cli import app

    user = tmp_path / "bad.toml"
    user.write_text(f"[design]\n{line}\n")
    with pytest.raises(InputError) as info:
        load_profile(user)
    assert any(message in p for p in info.value.problems), info.value.problems
    result = CliRunner().invoke(app, ["limits", "--profile", str(user)], env={"COLUMNS": "300"})
    assert result.exit_code == 2 and message in result.output, result.output
