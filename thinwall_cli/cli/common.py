"""What the commands share: the one translation of input errors into a message and exit
code 2 (`input_errors`), the result path checked and locked before any computation
(`writing`), clean stops on SIGINT, SIGTERM and SIGHUP (`stoppable`), progress on stderr
(`Progress`), the PNG writer, the click options, and `run_stages`, which runs a command's
stages into one result file."""
from __future__ import annotations

import contextlib
import functools
import os
import signal
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import click
import numpy as np

from thinwall_cli.case import LoadedCase
from thinwall_cli.case.messages import plural  # noqa: F401  (the commands' one plural)
from thinwall_cli.errors import InputError, WorkerDied
from thinwall_cli.part.files import load_case
from thinwall_cli.studies.common import blas_on_one_thread

INPUT_ERROR = 2


def fail(message: str) -> None:
    end_line()
    click.echo(f"error: {message}", err=True)
    sys.exit(INPUT_ERROR)


def input_errors(fn):
    """Turn every `InputError` (case, part file, result file, lock) into its message on
    stderr and exit code 2: the one place the command line translates errors."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        _SAID.clear()  # a new command
        try:
            return fn(*args, **kwargs)
        except InputError as exc:
            fail(str(exc))

    return wrapper


def tube_case(path) -> LoadedCase:
    """Load a case that must describe a part: a tube or a workpiece source (modes, calibrate)."""
    loaded = load_case(path)
    if not loaded.case.has_part:
        fail(f"{path}: tube: expected tube, material and damping sections (or a workpiece source); found a "
              f"{'1-DOF' if loaded.case.sdof else 'tuning'} case")
    return loaded


def result_path(loaded: LoadedCase, out: str | None) -> Path:
    out_dir = Path(out) if out else Path("results") / loaded.name
    return out_dir / f"{loaded.name}.h5"


@contextlib.contextmanager
def writing(loaded: LoadedCase, out: str | None):
    """The result path, checked before any computation (its directory can be created and
    written, the result is not a directory) and locked against a second writer."""
    from thinwall_cli.results.store import check_result, result_lock

    path = result_path(loaded, out)
    where = f"--out {out}" if out else f"output directory {path.parent}"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test.", dir=path.parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        fail(f"{where}: expected a directory that can be created and written; found {exc.strerror or exc}")
    if path.exists() and not path.is_file():
        fail(f"{path}: expected a result file; found a directory")
    if path.exists():  # this run adds to it: it must be ours and readable
        check_result(path, hint="move it away to start a new one (nothing was computed)")
    with result_lock(path):
        yield path


class Interrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP while a command computes (joblib treats it as a
    KeyboardInterrupt: the workers are stopped)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum
        self.name = signal.Signals(signum).name


@contextlib.contextmanager
def stoppable():
    """SIGINT, SIGTERM and SIGHUP raise `Interrupted` in the main thread (once: a second
    signal during the clean-up, which flushes and releases the lock, is ignored), also where
    a shell started us with SIGINT ignored (a background job): a stop must be clean."""
    raised = []

    def handler(signum, frame):
        if not raised:
            raised.append(signum)
            raise Interrupted(signum)

    names = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    before = {s: signal.signal(s, handler) for s in names}
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)


_OPEN_LINE = []  # a progress line rewritten in place on the terminal, not yet ended


def end_line() -> None:
    """End a progress line left open on the terminal, so that a message starts on a line of
    its own (and no blank line is printed where none was open)."""
    if _OPEN_LINE:
        _OPEN_LINE.clear()
        click.echo("", err=True)


def progress_line(text: str, done: bool) -> None:
    """A progress line rewritten in place on the terminal, ended when ``done``."""
    click.echo("\r" + text + "   ", err=True, nl=done)
    if done:
        _OPEN_LINE.clear()
    elif not _OPEN_LINE:
        _OPEN_LINE.append(True)


_SAID: set = set()  # the warnings this command has printed (each stage may see the same part)


def warn(messages) -> None:
    """Each message once per command, as ``warning: …`` on stderr."""
    for m in messages:
        if m and m not in _SAID:
            _SAID.add(m)
            end_line()
            click.echo(f"warning: {m}", err=True)


def write_plots(result_file: Path, out_dir: Path | None = None) -> list[Path]:
    from thinwall_cli.plots import figures_for
    from thinwall_cli.results.store import read_result

    result = read_result(result_file)
    figs = figures_for(result)
    out_dir = out_dir or result_file.parent
    if figs:
        out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figs.items():
        target = out_dir / f"{result_file.stem}_{name}.png"
        tmp = target.with_name(f".{target.name}.tmp.png")
        fig.savefig(tmp, dpi=130)
        tmp.replace(target)
        written.append(target)
    return written


CASE = click.argument("case", type=click.Path(exists=True, dir_okay=False))


PLOTS = click.option("--plots/--no-plots", default=True, show_default=True, help="Also write the PNG figures.")


OUT = click.option("--out", type=click.Path(file_okay=False),
                   help="Output directory (default: results/<case name>).")


@dataclass(frozen=True)
class Stage:
    """One study of a case as a command runs it: ``applies(case)``; ``run(loaded, path,
    options)`` computes, writes its groups and prints its summary from what it computed;
    ``needs`` is what a case must have for it; a ``resumable`` one keeps its finished
    speeds when stopped."""

    name: str
    applies: Callable
    run: Callable
    needs: str
    resumable: bool = False


class Progress:
    """Progress on stderr: a rewritten line with rate and ETA on a terminal; off a terminal
    (make, a pipe) a line every ``every`` seconds and the final one. ``note`` prints a
    one-off message (resume, work estimate) the same way."""

    def __init__(self, quiet: bool, every: float = 5.0, stage: str = "lobes", unit: str = "speeds"):
        self.quiet = quiet
        self.stage = stage
        self.unit = unit
        self.tty = sys.stderr.isatty()
        self.start = {}
        self.every = every
        self.last = {}
        self.line = {}
        self.first_done = {}

    def note(self, message: str) -> None:
        if not self.quiet:
            end_line()
            click.echo(message, err=True)

    def __call__(self, variant: str, done: int, total: int) -> None:
        if self.quiet:
            return
        import time

        now = time.monotonic()
        t0, first = self.start.setdefault(variant, (now, done))
        elapsed = now - t0
        unit = "intervals" if variant.endswith(" trace") else variant if variant == "stations" else self.unit
        line = f"{self.stage} {variant}: {done}/{total} {unit}, {elapsed:.1f} s"
        # the rate from the first finished item on: the time before it (starting workers, the
        # first items' whole duration) is not a rate, and would inflate the first ETA
        t1, done1 = self.first_done.setdefault(variant, (now, done)) if done > first else (None, None)
        if done1 is not None and done >= done1 + 2 and done < total and now > t1:
            rate = (done - done1) / (now - t1)
            line += f", {rate:.2f} {unit}/s, ETA {(total - done) / rate:.0f} s"
        self.line[variant] = line
        if self.tty:
            progress_line(line, done == total)
        elif done == total or now - self.last.get(variant, t0) >= self.every:
            self.last[variant] = now
            click.echo(line, err=True)

    def busy(self, variant: str, items) -> None:
        """Every few seconds from the sweep's heartbeat: what the workers are doing now,
        after the last count line (the rewritten line on a terminal, a new line off one;
        nothing when a count line was printed within ``every`` seconds)."""
        import time

        items = [it for it in items if it[1] >= 2.0]  # only the speeds that take long
        if self.quiet or not items:
            return
        now = time.monotonic()
        if not self.tty and now - self.last.get(variant, 0.0) < self.every:
            return
        self.last[variant] = now
        shown = "; ".join(f"{label} for {seconds:.0f} s: {text}" for label, seconds, text in items[:2])
        more = f" (+{len(items) - 2} more)" if len(items) > 2 else ""
        line = f"{self.line.get(variant, f'{self.stage} {variant}')}; in flight: {shown}{more}"
        if self.tty:
            progress_line(line[:200], False)
        else:
            click.echo(line, err=True)


def limit_text(kappa: float) -> str:
    """An uncontrolled κ_crit as text."""
    if np.isnan(kappa):
        return "kappa_crit not certified"
    return "stable to the section's kappa.max" if np.isinf(kappa) else f"kappa_crit {kappa:.4g} N/m"


def range_text(r, below: str, at: str) -> str:
    """A controller's κ range as text: nowhere stable below ``below``, or the range, flagged
    when it does not hold ``at``."""
    if np.isnan(r.low):
        return f"stable nowhere below {below}"
    text = f"[{r.low:.4g}, {r.high:.4g}]"
    return text if r.stable_at_target else text + f" (NOT stable at {at})"


def run_stages(loaded: LoadedCase, stages, out, plots: bool, missing: str | None = None, **options) -> None:
    """The ``stages`` that apply to the case into one locked result file, then the figures,
    with BLAS on one thread (`studies.common.blas_on_one_thread`: the same numbers whatever
    thread count the machine's BLAS would pick; the parallelism is the --jobs workers').
    None applying is an input error: ``missing``, or what the first stage needs."""
    chosen = [s for s in stages if s.applies(loaded.case)]
    if not chosen:
        fail(missing or f"{loaded.path}: {stages[0].name}: expected {stages[0].needs}; found none")
    from thinwall_cli.case.checks import plausibility_warnings

    warn(plausibility_warnings(loaded.case))
    phase, resumable = "setup", False  # what runs, for the message when stopped
    try:
        with stoppable(), writing(loaded, out) as path, blas_on_one_thread(), contextlib.ExitStack() as stack:
            if options.get("backend") == "dask" and not options.get("scheduler"):
                from thinwall_cli.parallel.sweep import local_dask  # one local cluster for the whole command

                options = {**options, "scheduler": stack.enter_context(local_dask(options["jobs"]))}
            from thinwall_cli.studies.convergence import resolve_mesh

            phase = "the mesh's convergence"
            quiet = options.get("quiet", False)
            loaded = resolve_mesh(loaded, path, Progress(quiet).note, warn)
            for stage in chosen:
                phase, resumable = stage.name, stage.resumable
                stage.run(loaded, path, options)
            click.echo(f"wrote {path}")
            if plots:
                phase, resumable = "plots", False
                for p in write_plots(path):
                    click.echo(f"wrote {p}")
    except Interrupted as exc:
        import shlex

        command = shlex.join(["thinwall", *(a for a in sys.argv[1:] if a != "--no-resume")])  # the rerun resumes
        path = result_path(loaded, out)
        if not path.exists():
            kept = "nothing was written; rerun: "
        elif resumable:
            kept = f"the speeds finished so far are in {path}; rerun the same command to resume: "
        else:
            kept = f"the stages before it are in {path}; rerun: "
        end_line()
        click.echo(f"stopped by {exc.name} during {phase}: {kept}{command}", err=True)
        sys.exit(128 + exc.signum)
    except WorkerDied as exc:
        click.echo(f"error: {exc}; rerunning resumes", err=True)
        sys.exit(1)


JOBS = click.option("--jobs", "-j", type=click.IntRange(min=1), default=1, show_default=True,
                    help="Worker processes (one speed per task, BLAS pinned to one thread).")
BACKEND = click.option("--backend", type=click.Choice(["loky", "dask"]), default="loky", show_default=True,
                       help="joblib backend: loky (local processes) or dask (dask.distributed).")
SCHEDULER = click.option("--scheduler", default=None, metavar="ADDR",
                         help="dask scheduler address (tcp://host:8786); default: a LocalCluster of --jobs workers.")
RESUME = click.option("--resume/--no-resume", default=True, show_default=True,
                      help="Reuse speeds already computed from the same inputs (comments and descriptions do not count).")
QUIET = click.option("--quiet", "-q", is_flag=True, help="No progress on stderr.")


def sweep_options(fn):
    """CASE, --out, --plots and the sweep options shared by `lobes` and `run`."""
    for option in reversed((CASE, OUT, PLOTS, JOBS, BACKEND, SCHEDULER, RESUME, QUIET)):
        fn = option(fn)
    return fn
