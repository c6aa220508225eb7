"""The documentation matches the code: every canonical signal and every experiment-file
key is on the nomenclature page, every library module on the architecture map, and the
README's Quick start has exactly the two commands CI and users run."""

from __future__ import annotations

import re
from pathlib import Path

from fswlog import params
from fswlog.signals import LOG_SIGNALS, REPLAY_SIGNALS

REPO = Path(__file__).resolve().parent.parent


def test_nomenclature_lists_every_signal_and_key():
    page = (REPO / "docs" / "nomenclature.md").read_text(encoding="utf-8")
    for s in (*LOG_SIGNALS, *REPLAY_SIGNALS):
        assert f"`{s.name}`" in page, s.name
    for section, keys in params._TYPES.items():
        assert f"`[{section}]`" in page, section
        for key in keys:
            assert f"`{key}`" in page, f"[{section}] {key}"


def test_architecture_map_names_every_module():
    page = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    for path in sorted((REPO / "fswlog").rglob("*.py")):
        rel = path.relative_to(REPO).as_posix()
        if path.name == "__init__.py":
            continue
        assert f"`{rel}`" in page, rel


def test_quick_start_has_two_commands_and_ci_runs_the_second():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    block = readme.split("## Quick start", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    commands = [ln for ln in block.splitlines() if ln.strip() and not ln.startswith("#")]
    assert len(commands) == 2
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8")
    assert commands[1].strip() in ci
    assert "sample_logs" in commands[0] and "campaign" in commands[0]


def _cli_names():
    from fswlog.cli.main import COMMANDS

    return list(COMMANDS)


def test_readme_lists_every_command():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    for name in _cli_names():
        assert re.search(rf"`fswlog {name}\b", readme), name


def _doc_keys(page: str, section: str) -> set[str]:
    """The keys in the table under ``## `[section]` `` of docs/mapping.md."""
    part = page.split(f"## `[{section}]`", 1)[1].split("\n## ", 1)[0]
    return set(re.findall(r"^\| `([^`]+)` \|", part, flags=re.M))


def test_mapping_page_documents_every_key_the_parser_accepts():
    from fswlog.io import mapping
    from fswlog.io.timestamps import TIME_FORMATS

    page = (REPO / "docs" / "mapping.md").read_text(encoding="utf-8")
    headings = set(re.findall(r"^## `\[([^\]]+)\]`", page, flags=re.M))
    assert headings == {"columns", "units", "csv", 'files."NAME"'}
    assert {h.split(".")[0] for h in headings} == set(mapping.SECTIONS)
    assert _doc_keys(page, "csv") == set(mapping.CSV_KEYS)
    assert _doc_keys(page, 'files."NAME"') == set(mapping.FILE_KEYS)
    formats = _doc_keys(page, "units")
    assert formats == set(TIME_FORMATS)
    # the example at the top loads
    example = page.split("```toml", 1)[1].split("```", 1)[0]
    import tomllib

    m = mapping.mapping_from_dict(tomllib.loads(example))
    assert m.time_format == "epoch_ms" and m.offsets_s == {"TC.csv": 0.42}


def test_mapping_page_names_every_command_with_a_map_option():
    import click

    from fswlog.cli import main

    def has_map(cmd: click.Command | None) -> bool:
        if isinstance(cmd, click.Group):
            return all(has_map(sub) for sub in cmd.commands.values())
        return cmd is not None and any(p.name == "mapping" for p in cmd.params)

    ctx = click.Context(main)
    have = {n for n in main.list_commands(ctx) if has_map(main.get_command(ctx, n))}
    # every command that reads a raw log
    assert {"inspect", "ingest", "export", "replay", "report", "view", "campaign"} <= have
    part = (REPO / "docs" / "mapping.md").read_text(encoding="utf-8").split(
        "## Where fswlog finds it", 1)[1].split("\n## ", 1)[0]
    assert {c for c in have if f"`fswlog {c}`" in part} == have
