"""Every `thinwall` command line of the documentation runs somewhere.

The command lines are those starting with `thinwall ` in the fenced ```sh blocks of README.md
and docs/*.md. A fast one (validate of any case, `--help`, modes of the paper's FEM case, tune
of the two-mass case, identify of the tap test, lobes / run of the smoke case, plot / export of
a result those write) is run here through click's CliRunner, its outputs redirected into
tmp_path, and must exit 0. Any other must appear, up to its --out and --jobs options, in a
recipe of `make smoke` or `make figures` (with their dependencies), so it is run there.
"""
from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

from click.testing import CliRunner

from thinwall_cli import load_case
from thinwall_cli.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]

# (command, case) pairs fast enough to run here; validate and --help of anything are fast too
FAST_CASES = {
    ("modes", "configs/paper/table_3_2.yaml"),
    ("tune", "configs/paper/fig_7_3.yaml"),
    ("identify", "configs/examples/tap_test.yaml"),
    ("lobes", "configs/examples/smoke.yaml"),
    ("run", "configs/examples/smoke.yaml"),
}
PRODUCERS = {"modes", "tune", "identify", "lobes", "run"}
OUTPUT_OPTIONS = {"--out", "--csv", "--modal", "--mesh"}   # their values are redirected into tmp_path
IGNORED_OPTIONS = {"--out", "--jobs", "-j"}                 # not compared with the Makefile


def doc_commands() -> list[tuple[str, list[str]]]:
    """(where, argv after `thinwall`) of every `thinwall ` line in a ```sh block."""
    found = []
    for path in DOCS:
        fence = None                       # the language of the open fence, None outside
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            text = line.strip()
            if text.startswith("```"):
                fence = text[3:].strip() if fence is None else None
                continue
            if fence == "sh" and text.startswith("thinwall "):
                argv = shlex.split(text, comments=True)[1:]
                found.append((f"{path.relative_to(ROOT)}:{number}", argv))
    return found


def strip_options(argv: list[str]) -> list[str]:
    """argv without --out/--jobs/-j and their values (the Makefile chooses those)."""
    kept, skip = [], False
    for token in argv:
        if skip:
            skip = False
        elif token in IGNORED_OPTIONS:
            skip = True
        elif not any(token.startswith(o + "=") for o in IGNORED_OPTIONS):
            kept.append(token)
    return kept


def make_commands() -> list[list[str]]:
    """The `thinwall` invocations of the recipes of `make smoke figures`, as argv lists."""
    listing = subprocess.run(["make", "-n", "-B", "--no-print-directory", "smoke", "figures"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout
    commands = []
    for line in listing.splitlines():
        for match in re.finditer(r"(?:^|[\s;])(?:\S*/)?thinwall\s+([^;|&]*)", line):
            commands.append(strip_options(shlex.split(match.group(1))))
    return commands


def case_of(argv: list[str]) -> str | None:
    positional = [t for t in argv[1:] if not t.startswith("-")]
    return positional[0] if positional else None


def result_of(argv: list[str]) -> str:
    """The result file (repo-relative, as documented) a producing command writes."""
    case = case_of(argv)
    out = argv[argv.index("--out") + 1] if "--out" in argv else None
    name = load_case(ROOT / case).case.name
    return f"{out or f'results/{name}'}/{name}.h5"


def is_fast(argv: list[str], produced: set[str]) -> bool:
    if "--help" in argv or "-h" in argv or argv in (["--version"], []):
        return True
    command = argv[0]
    if command == "validate":
        return True
    if command in ("plot", "export"):
        return case_of(argv) in produced
    return (command, case_of(argv)) in FAST_CASES


def redirected(argv: list[str], tmp: Path) -> list[str]:
    """argv for the CliRunner: outputs and results under tmp, one worker, no figures where
    the command can skip them (plot draws them from the result)."""
    command = main.commands.get(argv[0]) if argv else None
    args, i = [argv[0]] if argv else [], 1
    while i < len(argv):
        token = argv[i]
        if token in ("--jobs", "-j"):
            i += 2
            continue
        if token in OUTPUT_OPTIONS and i + 1 < len(argv):
            value = argv[i + 1]
            args += [token, value if Path(value).is_absolute() else str(tmp / value)]
            i += 2
            continue
        args.append(str(tmp / token) if token.startswith("results/") else token)
        i += 1
    if command is not None and argv[0] in PRODUCERS and "--out" not in argv and "--help" not in argv:
        args += ["--out", str(tmp / Path(result_of(argv)).parent)]
    if command is not None and any(p.name == "plots" for p in command.params) and "--help" not in argv:
        args.append("--no-plots")
    return args


STAGE = {"validate": 0, "modes": 1, "tune": 1, "identify": 1, "lobes": 2, "run": 2, "plot": 3, "export": 3}


def test_doc_commands_exist():
    """There are documented commands, and each names a command and paths that exist."""
    commands = doc_commands()
    assert len(commands) >= 10, commands
    for where, argv in commands:
        assert not argv or argv[0] in main.commands or argv[0].startswith("-"), f"{where}: no command {argv[0]}"
        for token in argv[1:]:
            if token.startswith("configs/"):
                assert (ROOT / token).exists(), f"{where}: {token} does not exist"


def test_doc_commands_run(tmp_path, monkeypatch):
    """Every documented command: run here (fast) or by `make smoke` / `make figures`."""
    monkeypatch.chdir(ROOT)
    commands = doc_commands()
    produced = {result_of(a) for w, a in commands
                if a and a[0] in PRODUCERS and (a[0], case_of(a)) in FAST_CASES and "--help" not in a}
    fast = [(w, a) for w, a in commands if is_fast(a, produced)]
    slow = [(w, a) for w, a in commands if not is_fast(a, produced)]
    made = make_commands() if slow else []
    missing = [f"{w}: thinwall {shlex.join(a)}" for w, a in slow if strip_options(a) not in made]
    assert not missing, "documented but neither fast nor run by make smoke/figures:\n" + "\n".join(missing)

    runner, done = CliRunner(), set()
    for where, argv in sorted(fast, key=lambda wa: STAGE.get(wa[1][0] if wa[1] else "", 0)):
        args = redirected(argv, tmp_path)
        if tuple(args) in done:
            continue
        done.add(tuple(args))
        result = runner.invoke(main, args)
        assert result.exit_code == 0, f"{where}: thinwall {shlex.join(argv)} -> {result.exit_code}\n{result.output}"


def test_every_relative_link_of_the_docs_resolves():
    """A link in README.md, CHANGELOG.md or docs/ to a file of the repository points at one
    that exists."""
    missing = []
    for path in [*DOCS, ROOT / "CHANGELOG.md"]:
        for m in re.finditer(r"\]\(([^)#\s]+)(#[^)]*)?\)", path.read_text(encoding="utf-8")):
            target = m.group(1)
            if not target.startswith(("http://", "https://", "mailto:")) and not (path.parent / target).exists():
                missing.append(f"{path.relative_to(ROOT)}: {target}")
    assert not missing, "links to files that do not exist:\n" + "\n".join(missing)
