"""Every bad input and fault we know of, fed to hcs-gym's API and commands, counted by outcome.

Run: ``python experiments/robustness.py [--out runs/robustness] [--jobs 2] [--match TEXT]``
(about 10 minutes on 2 cores, longer when they are shared). The cases are data, in the
``robustness_*.py`` files beside this one: a category, the function or command, the bad input and
the documented outcome. The fixtures - a tiny dataset recorded by a scripted preset on 300 m roads,
a one-unit HCS model, a tiny BC model, a similarity measure, a PPO policy trained for 64 samples -
are built once under ``OUT/fixtures``, then copied and damaged.

API cases run in this process (a SIGALRM timeout; the address space limited to its size at start +
4 GiB so a runaway allocation raises MemoryError); CLI cases run ``python -m agents.cli`` as
subprocesses in their own session, with a timeout and ``RLIMIT_AS`` of 4 GiB. What happens is
classified as:

* **crash** - a traceback, MemoryError, a signal, a timeout, or an API call raising anything but a
  ValueError (Gymnasium's own ``gymnasium.error.Error``, e.g. ``ResetNeeded``, counts as a refusal);
* **silent acceptance** - a bad input accepted (exit 0 / no exception), or a file's pickle payload ran;
* **unclear refusal** - refused, but the message lacks the offending option / argument / file
  (as typed, ``--n-s``; as a Python name, ``n_s``; or in words) or a word of what is wrong;
* **clear refusal**;
* **handled as documented** - an input documented as accepted (a clipped action, ``hcs-gym check``
  of a damaged dataset exiting 1 with a report, ``skip_damaged``), behaving as documented;
* **wrong refusal** - such an input refused, or accepted but not behaving as documented;
* **files lost** - a file under a case's guarded paths missing or changed (files the command owns,
  the dataset's metadata.json and index, may change; a file moved aside keeps its content), or an
  output a refused command left behind (an empty dataset);
* **not available** - the command does not exist in this checkout.

Printed: the machine line, one table per category (target x outcome), the totals, every case that is
not a clear refusal or handled as documented; ``OUT/robustness.csv`` lists every case.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import os
import resource
import signal
import subprocess
import sys
import time
import warnings
from collections import Counter
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from robustness_cases import (
    ACCEPT,
    Case,
    action_cases,
    env_option_cases,
    policy_input_cases,
    reset_cases,
    road_cases,
)
from robustness_cli import NUMERIC

import agents
from hcs_gym.reporting import add_out_argument, machine_line, markdown_table, script_parser

CRASH, SILENT, UNCLEAR, CLEAR, HANDLED, WRONG, LOST, NOT_AVAILABLE = (
    "crash",
    "silent acceptance",
    "unclear refusal",
    "clear refusal",
    "handled as documented",
    "wrong refusal",
    "files lost",
    "not available",
)
OUTCOMES = (CRASH, SILENT, UNCLEAR, CLEAR, HANDLED, WRONG, LOST, NOT_AVAILABLE)
GOOD = (CLEAR, HANDLED, NOT_AVAILABLE)
REPO = Path(agents.__file__).resolve().parents[1]
"""The checkout whose ``agents`` this process imported: the command-line cases run the same code."""
CLI_MEMORY_BYTES = 4 << 30
"""Address-space limit of every command-line case (4 GiB)."""
API_MEMORY_HEADROOM_BYTES = 4 << 30


@dataclass(frozen=True)
class Result:
    """What one case did."""

    case: Case
    outcome: str
    detail: str
    seconds: float


class CaseTimeout(BaseException):
    """An API case ran past its time (raised by SIGALRM)."""


# -- files -------------------------------------------------------------------------------------------


def _files(root: Path) -> list[Path]:
    if root.is_file():
        return [root]
    return [p for p in root.rglob("*") if p.is_file() and p.name != ".lock"] if root.is_dir() else []


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def snapshot(case: Case) -> dict[Path, str]:
    """SHA-256 of every guarded file that the case may not change."""
    return {p: _sha(p) for root in case.guard for p in _files(root) if p.name not in case.may_change}


def lost_files(case: Case, before: dict[Path, str]) -> list[str]:
    """Guarded files whose content is gone from the guarded paths (moved files keep theirs), and
    outputs that must not exist but do."""
    after = {_sha(p) for root in case.guard for p in _files(root)}
    lost = [str(path) for path, digest in before.items() if digest not in after]
    return lost + [f"left behind: {path}" for path in case.absent if path.exists()]


# -- classification ----------------------------------------------------------------------------------


def one_line(text: str, limit: int = 300) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def refusal(case: Case, message: str) -> tuple[str, str]:
    """A refusal of ``case``: clear when ``message`` names the thing and what is wrong."""
    if case.expected == ACCEPT:
        return WRONG, f"refused a valid input: {one_line(message)}"
    text = message.lower()
    named = any(name.lower() in text for name in case.names)
    said = any(word.lower() in text for word in case.problems)
    if named and said:
        return CLEAR, one_line(message)
    missing = [what for what, ok in (("the thing", named), ("what is wrong", said)) if not ok]
    return UNCLEAR, f"lacks {' and '.join(missing)}: {one_line(message)}"


def acceptance(case: Case, result: object) -> tuple[str, str]:
    """An accepted ``case``: handled when documented so and its check passes."""
    if case.expected != ACCEPT:
        return SILENT, f"accepted; returned {one_line(repr(result), 160)}"
    problem = case.accept_check(result) if case.accept_check is not None else None
    return (HANDLED, "as documented") if problem is None else (WRONG, f"accepted, but {problem}")


@contextlib.contextmanager
def alarm(seconds: float) -> Iterator[None]:
    def expire(signum: int, frame: object) -> None:
        raise CaseTimeout

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def run_api(case: Case) -> tuple[str, str]:
    """Call the case in this process and classify what happened."""
    import gymnasium as gym

    assert case.call is not None
    try:
        with alarm(case.timeout_s), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = case.call()
    except CaseTimeout:
        return CRASH, f"timeout after {case.timeout_s:g} s"
    except MemoryError as error:
        return CRASH, f"MemoryError {one_line(str(error))}"
    except (ValueError, gym.error.Error) as error:
        return refusal(case, f"{type(error).__name__}: {error}")
    except Exception as error:
        return CRASH, f"{type(error).__name__}: {one_line(str(error))}"
    return acceptance(case, result)


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (CLI_MEMORY_BYTES, CLI_MEMORY_BYTES))


def cli_env() -> dict[str, str]:
    """The environment of the command-line cases: this checkout first, no display, no sound."""
    env = dict(os.environ)
    env.update(PYTHONPATH=os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    env.update(SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    return env


def run_cli(case: Case, cwd: Path) -> tuple[str, str]:
    """Run ``python -m agents.cli ARGV`` and classify what happened."""
    assert case.argv is not None
    process = subprocess.Popen(
        [sys.executable, "-m", "agents.cli", *case.argv],
        cwd=cwd,
        env=cli_env(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        errors="replace",
        preexec_fn=_limit_memory,
        start_new_session=True,
    )
    try:
        out, err = process.communicate(timeout=case.timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate()
        return CRASH, f"timeout after {case.timeout_s:g} s (still running: the input was not refused)"
    code = process.returncode
    if code < 0:
        return CRASH, f"killed by signal {signal.Signals(-code).name}: {one_line(err[-300:])}"
    if "Traceback (most recent call last)" in err or "MemoryError" in err:
        return CRASH, f"exit {code}: {one_line(err[-400:])}"
    if case.expected == ACCEPT and case.accept_check is not None:
        problem = case.accept_check((code, out + err))
        return (HANDLED, "as documented") if problem is None else (WRONG, problem)
    if code == 0:
        return acceptance(case, f"exit 0: {one_line(out[-200:], 200)}")
    message = "\n".join(line for line in err.splitlines() if "error" in line.lower()) or err or out
    return refusal(case, f"exit {code}: {message}")


def run_case(case: Case, cwd: Path, available: set[str]) -> Result:
    """Run one case with its file guards; the files-lost and payload checks come first."""
    start = time.perf_counter()
    if case.needs_command is not None and case.needs_command not in available:
        return Result(case, NOT_AVAILABLE, f"no command {case.needs_command!r} in this checkout", 0.0)
    before = snapshot(case)
    outcome, detail = run_cli(case, cwd) if case.argv is not None else run_api(case)
    lost = lost_files(case, before)
    if lost:
        outcome, detail = LOST, f"{'; '.join(lost[:3])} (besides: {outcome}: {detail})"
    elif case.marker is not None and case.marker.exists():
        outcome, detail = SILENT, f"the file's pickle payload ran (then: {outcome}: {detail})"
    return Result(case, outcome, detail, time.perf_counter() - start)


# -- the run -----------------------------------------------------------------------------------------


def all_cases(root: Path) -> list[Case]:
    """Build the fixtures under ``root`` and every case over them."""
    import robustness_cli as cli
    import robustness_cli_files as cli_files
    import robustness_datasets as datasets
    import robustness_models as model_files
    import robustness_similarity as similarity
    from robustness_fixtures import build_fixtures

    fx = build_fixtures(root)
    damaged, models = datasets.damaged_datasets(fx), model_files.damaged_models(fx)
    return [
        *action_cases(),
        *reset_cases(),
        *env_option_cases(),
        *road_cases(),
        *policy_input_cases(fx),
        *datasets.recording_cases(fx, damaged),
        *model_files.model_file_cases(fx, models),
        *similarity.similarity_cases(fx),
        *cli.numeric_cases(fx),
        *cli.path_cases(fx),
        *cli_files.existing_output_cases(fx),
        *cli_files.damaged_input_cases(fx, damaged, models),
    ]


def limit_own_memory() -> None:
    """Cap this process's address space at its current size + 4 GiB (API cases)."""
    size_kib = next(
        int(line.split()[1])
        for line in Path("/proc/self/status").read_text().splitlines()
        if line.startswith("VmSize")
    )
    limit = size_kib * 1024 + API_MEMORY_HEADROOM_BYTES
    resource.setrlimit(resource.RLIMIT_AS, (limit, resource.getrlimit(resource.RLIMIT_AS)[1]))


def run_all(cases: list[Case], cwd: Path, available: set[str], jobs: int) -> list[Result]:
    """CLI cases on ``jobs`` worker threads while the API cases run here; results in case order."""
    cli = [c for c in cases if c.argv is not None]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {id(c): pool.submit(run_case, c, cwd, available) for c in cli}
        api = {id(c): run_case(c, cwd, available) for c in cases if c.argv is None}
        return [api[id(c)] if id(c) in api else futures[id(c)].result() for c in cases]


def report(results: list[Result]) -> str:
    """One table per category (target x outcome), the totals, and every case not clear or handled."""
    lines = []
    shown = [o for o in OUTCOMES if any(r.outcome == o for r in results)] or [CLEAR]
    for category in dict.fromkeys(r.case.category for r in results):
        rows = []
        for target in dict.fromkeys(r.case.target for r in results if r.case.category == category):
            counts = Counter(
                r.outcome for r in results if (r.case.category, r.case.target) == (category, target)
            )
            rows.append([target, *(counts[o] for o in shown), sum(counts.values())])
        lines += [
            f"\n## {category}\n",
            markdown_table(rows, ["target", *shown, "cases"], "l" + "r" * (len(shown) + 1)),
        ]
    totals = Counter(r.outcome for r in results)
    lines += [
        "\n## totals\n",
        markdown_table(
            [[o, totals[o]] for o in OUTCOMES] + [["cases", len(results)]], ["outcome", "cases"], "lr"
        ),
    ]
    bad = [r for r in results if r.outcome not in GOOD]
    lines.append(f"\n## the {len(bad)} cases that are not clear refusals or handled as documented\n")
    lines += [
        f"* [{r.outcome}] {r.case.category} / {r.case.target} / {r.case.bad_input}: {r.detail}" for r in bad
    ]
    return "\n".join(lines)


def case_list(cases: list[Case]) -> str:
    """The cases as Markdown, for the docs: per category and target, the bad inputs (*(documented)*:
    accepted as documented; every other one is to be refused clearly)."""
    lines = []
    for category in dict.fromkeys(c.category for c in cases):
        lines.append(f"\n### {category}\n")
        for target in dict.fromkeys(c.target for c in cases if c.category == category):
            chosen = [c for c in cases if (c.category, c.target) == (category, target)]
            if category == NUMERIC:  # "--option value": one entry per option
                values: dict[str, list[str]] = {}
                for c in chosen:
                    option, _, value = c.bad_input.partition(" ")
                    values.setdefault(option, []).append(value)
                inputs = [f"`{option} {', '.join(shown)}`" for option, shown in values.items()]
            else:
                inputs = [
                    f"`{c.bad_input}`" + (" *(documented)*" if c.expected == ACCEPT else "") for c in chosen
                ]
            lines.append(f"* `{target}`: " + "; ".join(dict.fromkeys(inputs)))
    return "\n".join(lines)


def write_csv(results: list[Result], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["category", "target", "bad_input", "expected", "outcome", "detail", "seconds", "argv"]
        )
        for r in results:
            argv = "" if r.case.argv is None else " ".join(("hcs-gym", *r.case.argv))
            writer.writerow(
                [
                    r.case.category,
                    r.case.target,
                    r.case.bad_input,
                    r.case.expected,
                    r.outcome,
                    r.detail,
                    f"{r.seconds:.2f}",
                    argv,
                ]
            )
    return path


def main(argv: list[str] | None = None) -> int:
    parser = script_parser(__doc__)
    add_out_argument(parser, "runs/robustness")
    parser.add_argument("--jobs", type=int, default=2, help="command-line cases run at once (default 2)")
    parser.add_argument("--match", default=None, help="only the cases whose target or bad input holds TEXT")
    parser.add_argument("--list", action="store_true", help="print the cases as Markdown and stop")
    args = parser.parse_args(argv)
    from agents.cli import build_parser

    start = time.perf_counter()
    print(machine_line())
    commands = build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    available = set(commands)
    out: Path = args.out.resolve()
    cases = all_cases(out / "fixtures")
    if args.match:
        cases = [c for c in cases if args.match.lower() in f"{c.target} {c.bad_input}".lower()]
    if args.list:
        print(case_list(cases))
        return 0
    cwd = out / "cwd"
    cwd.mkdir(parents=True, exist_ok=True)
    n_cli = sum(c.argv is not None for c in cases)
    print(f"{len(cases)} cases ({n_cli} command lines), fixtures in {out / 'fixtures'}")
    limit_own_memory()
    results = run_all(cases, cwd, available, args.jobs)
    print(report(results))
    csv_path = write_csv(results, out / "robustness.csv")
    print(f"\n{len(results)} cases in {time.perf_counter() - start:.0f} s -> {csv_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
