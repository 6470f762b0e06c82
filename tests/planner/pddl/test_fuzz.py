"""Fuzzing the PDDL domain / problem parser and the stream-declaration parser with hypothesis:
generated S-expression-like text, and mutations (deletions, insertions, swaps, truncations) of
the PDDL files the project ships and, where the benchmark set lies beside the repository, of a
few of its files.  Whatever the input, the parser either returns or raises ``PDDLError`` with a
``file:line:col`` inside the text, never another exception, and within 1 s per input."""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_pddl_fragment import FULL_DOMAIN, FULL_PROBLEM
from test_pddl_streams import DOMAIN as STREAM_DOMAIN
from test_pddl_streams import STREAMS

from lazytamp.planner.pddl import PDDLError, parse_domain, parse_problem, parse_streams
from lazytamp.planner.pddl.model import Domain
from tests.planner.hand_domains import (
    BRIEFCASE_DOMAIN,
    BRIEFCASE_PROBLEM,
    DERIVED_DOMAIN,
    DERIVED_PROBLEM,
    QUANT_DOMAIN,
    QUANT_PROBLEM,
    ROADS_DOMAIN,
    ROADS_PROBLEM,
)

ROOT = Path(__file__).resolve().parents[3]
BENCHMARKS = ROOT / ".." / "shared" / "benchmarks"
PER_INPUT = 1.0  # seconds of the parsing thread's CPU time (wall time varies with the load)
FILE = "fuzz.pddl"

FUZZ = settings(
    max_examples=250,
    deadline=None,  # timed by the test itself (PER_INPUT), the same on every machine
    derandomize=True,  # the same inputs in every run: a failure is reproducible
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


# ---------------------------------------------------------------------------
# The inputs


def _shipped() -> list[tuple[str, str, str]]:
    """(kind, text, domain text) of the PDDL the project ships: each domain's domain and stream
    files, the test data, and the hand-written domains and problems of the tests."""
    out: list[tuple[str, str, str]] = []
    folders = sorted({p.parent for p in ROOT.glob("domains/*/domain.pddl")})
    folders += sorted({p.parent for p in ROOT.glob("tests/**/data/**/domain.pddl")})
    for folder in folders:
        domain = (folder / "domain.pddl").read_text()
        out.append(("domain", domain, ""))
        if (folder / "stream.pddl").exists():
            out.append(("streams", (folder / "stream.pddl").read_text(), domain))
    for dom, prob in (
        (BRIEFCASE_DOMAIN, BRIEFCASE_PROBLEM),
        (DERIVED_DOMAIN, DERIVED_PROBLEM),
        (QUANT_DOMAIN, QUANT_PROBLEM),
        (ROADS_DOMAIN, ROADS_PROBLEM),
        (FULL_DOMAIN, FULL_PROBLEM),
    ):
        out += [("domain", dom, ""), ("problem", prob, dom)]
    out.append(("streams", STREAMS, STREAM_DOMAIN))
    return out


def _benchmarks() -> list[tuple[str, str, str]]:
    """A few small files of the benchmark set: per folder its domain and first task (classical)
    or its domain and stream file (PDDLStream)."""
    out: list[tuple[str, str, str]] = []
    for folder in sorted((BENCHMARKS / "classical").glob("*/")):
        domain, task = folder / "domain.pddl", folder / "task01.pddl"
        if domain.exists() and task.exists() and task.stat().st_size < 20_000:
            out += [("domain", domain.read_text(), ""), ("problem", task.read_text(), "")]
    for folder in sorted((BENCHMARKS / "pddlstream").glob("*/")):
        domain, streams = folder / "domain.pddl", folder / "stream.pddl"
        if domain.exists() and streams.exists():
            text = domain.read_text()
            out += [("domain", text, ""), ("streams", streams.read_text(), text)]
    return out


SHIPPED = _shipped()
BENCHMARK_FILES = _benchmarks() if BENCHMARKS.is_dir() else []
_DOMAINS: dict[str, Domain | None] = {}


def _domain(text: str) -> Domain | None:
    """The parsed domain of a source (None: the file is read without its domain)."""
    if not text:
        return None
    if text not in _DOMAINS:
        try:
            _DOMAINS[text] = parse_domain(text, "domain.pddl")
        except PDDLError:  # a benchmark domain outside the fragment: read problems without it
            _DOMAINS[text] = None
    return _DOMAINS[text]


WORDS = [
    "define", "domain", "problem", "(domain", ":domain", ":requirements", ":strips", ":typing",
    ":adl", ":types", ":constants", ":predicates", ":functions", ":action", ":parameters",
    ":precondition", ":effect", ":derived", ":objects", ":init", ":goal", ":metric", "minimize",
    "maximize", "total-cost", "increase", "and", "or", "not", "imply", "exists", "forall",
    "when", "either", "object", "-", "=", "?x", "?y", "?", "a", "b", "p", "q", "t", "0", "1.5",
    "-3", "1e400", "nan", ":stream", ":inputs", ":outputs", ":certified", ":function",
    ":predicate", ":rule", ":fluents", ":wild", "stream", "ä", "İ", "ß", "\x00", ";", "'",
]  # fmt: skip
_atom = st.sampled_from(WORDS) | st.text(
    st.characters(codec="utf-8", exclude_characters="()"), min_size=1, max_size=6
)
SEXPR = st.recursive(_atom, lambda inner: st.lists(inner, max_size=6), max_leaves=60)
SECTIONS = [
    ":requirements", ":types", ":constants", ":predicates", ":functions", ":action",
    ":derived", ":objects", ":init", ":goal", ":metric", ":stream", ":function", ":predicate",
    ":rule", "domain", "problem", ":domain",
]  # fmt: skip
# a list headed by a section keyword, so that the generated text reaches each section's reader
SECTION = st.tuples(st.sampled_from(SECTIONS), st.lists(SEXPR, max_size=8)).map(
    lambda t: [t[0], *t[1]]
)


def _render(tree: object) -> str:
    if isinstance(tree, list):
        return "(" + " ".join(_render(t) for t in tree) + ")"
    return str(tree)


# the S-expression text, often inside a header, so that the parser gets past "(define ..."
HEADERS = [
    "{}",
    "(define (domain d) {})",
    "(define (domain d) (:requirements :adl :derived-predicates :action-costs) {})",
    "(define (problem p) (:domain d) {})",
    "(define (stream s) {})",
]
GENERATED = st.tuples(
    st.sampled_from(["domain", "problem", "streams"]),
    st.sampled_from(HEADERS),
    st.lists(SECTION | SEXPR, min_size=0, max_size=4),
    st.sampled_from(["", FULL_DOMAIN, ROADS_DOMAIN, STREAM_DOMAIN]),
)

# one edit of a text: (kind, position in [0, 1), length, what to insert)
EDIT = st.tuples(
    st.sampled_from(["delete", "insert", "swap", "truncate", "byte"]),
    st.floats(0.0, 1.0, exclude_max=True),
    st.integers(1, 40),
    st.sampled_from(WORDS) | st.text(max_size=4) | st.sampled_from(["(", ")", "((", "))"]),
)


def _edit(text: str, edit: tuple[str, float, int, str]) -> str:
    kind, where, length, word = edit
    i = int(where * (len(text) + 1))
    if kind == "delete":
        return text[:i] + text[i + length :]
    if kind == "insert":
        return text[:i] + word + text[i:]
    if kind == "swap":  # the span at i and the one after it change places
        a, b = text[i : i + length], text[i + length : i + 2 * length]
        return text[:i] + b + a + text[i + 2 * length :]
    if kind == "truncate":
        return text[:i]
    # "byte": one UTF-8 byte of the text replaced, read back as a file reader would
    raw = bytearray(text.encode())
    if raw:
        raw[min(i, len(raw) - 1)] = length * 6 % 256
    return raw.decode("utf-8", errors="replace")


# ---------------------------------------------------------------------------
# The check


@pytest.fixture(autouse=True)
def _quiet_collector():  # noqa: ANN202
    """What earlier tests left stays out of the collector's full passes while inputs are timed."""
    gc.collect()
    gc.freeze()
    yield
    gc.unfreeze()


def _parse(kind: str, text: str, domain_text: str) -> Callable[[], object]:
    domain = _domain(domain_text)
    if kind == "domain":
        return lambda: parse_domain(text, FILE)
    if kind == "problem":
        return lambda: parse_problem(text, FILE, domain)
    return lambda: parse_streams(text, FILE, domain)


def check_input(kind: str, text: str, domain_text: str = "") -> None:
    """Parse ``text`` as a ``kind`` file: a result or a located ``PDDLError``, within 1 s."""
    parse = _parse(kind, text, domain_text)
    t0 = time.thread_time()
    try:
        parse()
    except PDDLError as exc:
        loc = exc.location
        assert loc is not None, f"PDDLError without a location: {exc}"
        assert loc.file == FILE and loc.line >= 1 and loc.col >= 1, str(exc)
        lines = text.split("\n")
        assert loc.line <= len(lines), f"line {loc.line} past the end of the text: {exc}"
        assert loc.col <= len(lines[loc.line - 1]) + 1, f"column past the line's end: {exc}"
    elapsed = time.thread_time() - t0
    assert elapsed <= PER_INPUT, f"{elapsed:.2f} s for one input"


@FUZZ
@given(GENERATED)
def test_generated_s_expressions(case: tuple[str, str, list[object], str]) -> None:
    kind, header, trees, domain_text = case
    body = " ".join(_render(t) for t in trees)
    check_input(kind, header.format(body), domain_text)


@settings(FUZZ, max_examples=800)  # cheap: small files
@given(st.sampled_from(SHIPPED), st.lists(EDIT, min_size=1, max_size=4))
def test_mutated_shipped_files(
    source: tuple[str, str, str], edits: list[tuple[str, float, int, str]]
) -> None:
    kind, text, domain_text = source
    for edit in edits:
        text = _edit(text, edit)
    check_input(kind, text, domain_text)


@pytest.mark.shared
@pytest.mark.skipif(not BENCHMARK_FILES, reason=f"benchmarks not available: {BENCHMARKS} is absent")
@settings(FUZZ, max_examples=300)
@given(st.data())
def test_mutated_benchmark_files(data: st.DataObject) -> None:
    kind, text, domain_text = data.draw(st.sampled_from(BENCHMARK_FILES))
    for edit in data.draw(st.lists(EDIT, min_size=1, max_size=4)):
        text = _edit(text, edit)
    check_input(kind, text, domain_text)


def test_every_shipped_file_parses_unmutated() -> None:
    """The fuzzed sources themselves are valid (so a mutation is what breaks them)."""
    for kind, text, domain_text in SHIPPED + BENCHMARK_FILES:
        if kind == "problem" and domain_text and _domain(domain_text) is None:
            continue
        _parse(kind, text, domain_text)()


@pytest.mark.parametrize(
    "text",
    [
        "(define (domain d) (:predicates " + "(p) " * 60_000,  # wide: 60,000 closed lists inside
        "(define (domain d) (:action a :precondition " + "(" * 60_000,  # deep, on one line
    ],
    ids=["wide", "deep"],
)
def test_regression_guessing_the_unclosed_list_is_linear(text: str) -> None:
    # found by fuzzing: the guess of the list that lost its ')' sliced the line before each
    # list and moved its work list at every step, seconds for a few hundred kilobytes
    check_input("domain", text)
    with pytest.raises(PDDLError, match="never closed"):
        parse_domain(text, FILE)
