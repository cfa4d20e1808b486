"""Every command of README.md and docs/*.md runs as pasted (the docs convention of CONTRIBUTING.md).

From fenced blocks tagged ``sh`` (or untagged) every line whose first word is ``beamfilter``,
``python`` or ``make`` is a command; a line ending in ``\\`` continues on the next. Each command
runs with ``bash`` in a temporary directory holding a copy of ``examples/`` (the docs are written
for the repository root), with this checkout's ``.venv/bin`` first on ``PATH``, as after
``. .venv/bin/activate``. A command may use files written by the commands before it on the same
page, so the commands of a page run in page order in one directory. A line ending in
``# skip-test: WHY`` is not run. ```` ```python ```` blocks run as scripts in the same kind of
directory; a block of ``>>>`` lines runs as a doctest (outputs compared, ``...`` matches anything).

``make`` lines are not run: ``make demo``, ``make test`` and ``make bench`` set up the virtual
environment and run the demo, the suite (this test included) and the benchmarks, which would be
slow or recursive here (the demo has its own test). Each is checked with ``make -n TARGET`` in the
repository instead, so a renamed or missing target still fails.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
COMMAND_WORDS = ("beamfilter", "python", "make")
SKIP = re.compile(r"#\s*skip-test:\s*(?P<why>.*)$")
FENCE = re.compile(r"^(?P<indent>\s*)(?P<fence>```+|~~~+)\s*(?P<tag>[\w+-]*)")
#: A bound for one command; the docs show quick runs on small examples.
TIMEOUT = 120.0
#: Background commands (`... &`) still running when their page ends are stopped after this.
BACKGROUND_GRACE = 20.0


@dataclass(frozen=True)
class Command:
    """One documented command: where it is written and what it says."""

    page: Path
    line: int  # 1-based line of the page where the command starts
    kind: str  # "sh", "python" or "doctest"
    text: str
    skip: str | None = None

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    @property
    def id(self) -> str:
        first = self.text.splitlines()[0] if self.text else ""
        return f"{self.where}: {first[:60]}"


def _blocks(page: Path) -> Iterator[tuple[str, int, list[str]]]:
    """(tag, 1-based line of the block's first content line, lines) of each fenced block."""
    lines = page.read_text(encoding="utf-8").splitlines()
    k = 0
    while k < len(lines):
        m = FENCE.match(lines[k])
        if not m:
            k += 1
            continue
        fence, indent = m.group("fence"), len(m.group("indent"))
        body: list[str] = []
        j = k + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            body.append(lines[j][indent:] if lines[j][:indent].isspace() else lines[j])
            j += 1
        yield m.group("tag").lower(), k + 2, body
        k = j + 1


def commands_of(page: Path) -> list[Command]:
    """The commands of one page, in page order."""
    out: list[Command] = []
    for tag, first, body in _blocks(page):
        if tag in ("", "sh", "bash", "shell", "console"):
            k = 0
            while k < len(body):
                start = k
                parts = [body[k]]
                while parts[-1].rstrip().endswith("\\") and k + 1 < len(body):
                    k += 1
                    parts.append(body[k])
                k += 1
                text = "\n".join(parts).strip()
                words = text.split(None, 1)
                if not words or words[0] not in COMMAND_WORDS:
                    continue
                skip = SKIP.search(parts[-1])
                out.append(Command(page, first + start, "sh", text,
                                   skip.group("why").strip() if skip else None))
        elif tag in ("python", "py", "pycon"):
            text = "\n".join(body)
            skip = SKIP.search(body[0]) if body else None
            kind = "doctest" if any(b.lstrip().startswith(">>>") for b in body) else "python"
            out.append(Command(page, first, kind, text,
                               skip.group("why").strip() if skip else None))
    return out


ALL = [c for page in PAGES for c in commands_of(page)]


def _venv_env() -> dict[str, str]:
    env = dict(os.environ)
    bin_dir = str(Path(sys.executable).parent)
    env["PATH"] = bin_dir + os.pathsep + env.get("PATH", "")
    env["VIRTUAL_ENV"] = str(Path(bin_dir).parent)
    env.pop("PYTHONPATH", None)
    env["COLUMNS"] = "120"
    env["MPLBACKEND"] = "Agg"
    return env


@dataclass
class PageRun:
    """The commands of one page run in order, in one directory, each once (per test worker)."""

    directory: Path
    results: dict[int, subprocess.CompletedProcess[str] | str] = field(default_factory=dict)
    background: list[subprocess.Popen[str]] = field(default_factory=list)
    done: int = 0

    def stop_background(self) -> None:
        for proc in self.background:
            try:
                proc.wait(timeout=BACKGROUND_GRACE)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGTERM)
                proc.wait(timeout=10)
        self.background.clear()


class Runner:
    def __init__(self, base: Path) -> None:
        self.base = base
        self.pages: dict[Path, PageRun] = {}

    def page(self, page: Path) -> PageRun:
        if page not in self.pages:
            directory = self.base / re.sub(r"\W", "_", str(page.relative_to(ROOT)))
            directory.mkdir()
            # examples/ links to the package data of beamfilter.examples: copy the data only
            shutil.copytree(ROOT / "examples", directory / "examples",
                            ignore=shutil.ignore_patterns("__pycache__", "*.py"))
            self.pages[page] = PageRun(directory)
        return self.pages[page]

    def result(self, command: Command) -> subprocess.CompletedProcess[str] | str:
        """Run the page's commands up to ``command`` (those not run yet) and return its result."""
        mine = [c for c in ALL if c.page == command.page]
        run = self.page(command.page)
        target = mine.index(command)
        while run.done <= target:
            c = mine[run.done]
            run.results[run.done] = _run(c, run) if c.skip is None else "skipped"
            run.done += 1
        return run.results[target]

    def close(self) -> None:
        for run in self.pages.values():
            run.stop_background()


def _run(c: Command, run: PageRun) -> subprocess.CompletedProcess[str] | str:
    env = _venv_env()
    if c.kind == "sh":
        text = c.text.replace("\\\n", " ")
        if text.split(None, 1)[0] == "make":
            target = shlex.split(text, comments=True)[1:]
            return subprocess.run(["make", "-n", *target], cwd=ROOT, env=env, text=True,
                                  capture_output=True, timeout=TIMEOUT)
        if text.rstrip().endswith("&"):
            proc = subprocess.Popen(["bash", "-c", text.rstrip()[:-1]], cwd=run.directory,
                                    env=env, text=True, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, start_new_session=True)
            run.background.append(proc)
            return "started in the background"
        return _bash(text, run.directory, env)
    script = run.directory / f"snippet_{c.line}.py"
    if c.kind == "doctest":
        script.write_text(_doctest_script(c.text), encoding="utf-8")
    else:
        script.write_text(c.text + "\n", encoding="utf-8")
    return _bash(f"python {shlex.quote(script.name)}", run.directory, env)


def _bash(text: str, cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str] | str:
    proc = subprocess.Popen(["bash", "-c", text], cwd=cwd, env=env, text=True,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        return (f"did not finish within {TIMEOUT:.0f} s\nstdout:\n{out[-3000:]}\n"
                f"stderr:\n{err[-3000:]}")
    return subprocess.CompletedProcess(text, proc.returncode, out, err)


def _doctest_script(text: str) -> str:
    """A script that runs a ``>>>`` block as a doctest and exits 1 with the report on failure."""
    return (
        "import doctest, sys\n"
        f"text = {text!r}\n"
        "parser = doctest.DocTestParser()\n"
        "test = parser.get_doctest(text, {}, 'snippet', 'snippet', 0)\n"
        "flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE\n"
        "runner = doctest.DocTestRunner(optionflags=flags)\n"
        "runner.run(test, out=sys.stderr.write)\n"
        "sys.exit(1 if runner.failures else 0)\n"
    )


@pytest.fixture(scope="module")
def runner(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Runner]:
    r = Runner(tmp_path_factory.mktemp("docs"))
    yield r
    r.close()


def test_the_convention_finds_the_readme_commands() -> None:
    """The extractor itself: the README's commands are found, `\\` lines joined, skips read."""
    readme = commands_of(ROOT / "README.md")
    assert sum(c.kind == "sh" for c in readme) >= 10
    assert any("\\\n" in c.text for c in readme)


def test_a_skip_comment_and_a_continuation_are_understood(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text("text\n\n```sh\nbeamfilter a \\\n    --b c   # skip-test: hardware\n"
                    "echo no\nmake demo\n```\n\n```json\nbeamfilter not-a-command\n```\n"
                    "```python\nprint(1)\n```\n", encoding="utf-8")
    found = commands_of(page)
    assert [(c.line, c.kind, c.skip) for c in found] == [
        (4, "sh", "hardware"), (7, "sh", None), (14, "python", None)]
    assert found[0].text == "beamfilter a \\\n    --b c   # skip-test: hardware"


@pytest.mark.parametrize("command", ALL, ids=[c.id for c in ALL])
def test_documented_command_runs_as_pasted(command: Command, runner: Runner) -> None:
    if command.skip is not None:
        pytest.skip(f"{command.where}: {command.skip}")
    result = runner.result(command)
    what = f"{command.where}: this {command.kind} command failed:\n{command.text}\n"
    if isinstance(result, str):
        if result != "started in the background":
            pytest.fail(what + result, pytrace=False)
        return
    if result.returncode not in _allowed_exit_codes(command):
        pytest.fail(f"{what}exit code {result.returncode}\n--- stderr ---\n"
                    f"{result.stderr[-4000:]}\n--- stdout ---\n{result.stdout[-2000:]}",
                    pytrace=False)


def _allowed_exit_codes(command: Command) -> tuple[int, ...]:
    """0, or 3 where the docs say the answer is "impossible" (`# exit 3 ...` on the line)."""
    return (0, 3) if re.search(r"#.*\bexit 3\b", command.text) else (0,)
