"""The bad-input corpus (tests/data/bad_inputs/) in the suite.

Each case runs in a child process, as ``tools/bad_input_corpus.py`` runs it, and passes when
the package reacts as the case expects: REFUSED_CLEANLY for bad input (no traceback, a
message that names the file and the key), OK for a valid control. By default a seeded,
stratified sample (``bad_input_helpers.SAMPLE_SIZE`` cases, seed ``SAMPLE_SEED``: the same
cases in every run); ``--corpus=all`` runs every case (about 35 minutes on 2 cores),
``--corpus=TEXT`` the cases whose id contains TEXT (repeatable). A case the package fails
today is a strict xfail naming its issue (the data's ``xfail`` field); a case that cannot be
tested here (chmod as root) is skipped with the reason.
"""
import sys

import pytest

import bad_input_helpers as corpus

CASES = corpus.load_cases()


def pytest_generate_tests(metafunc):
    if "corpus_case" not in metafunc.fixturenames:
        return
    chosen = corpus.select_cases(CASES, metafunc.config.getoption("corpus"))
    metafunc.parametrize("corpus_case", [
        pytest.param(case, id=case["id"], marks=[pytest.mark.xfail(
            strict=True, reason=case["xfail"])] if case.get("xfail") else [])
        for case in chosen])


@pytest.fixture(scope="session")
def run_corpus_case(tmp_path_factory):
    """Runs one case in a folder of its own (removed afterwards) with the corpus' environment
    (its NUMBA_CACHE_DIR, a 4 GiB address-space limit, the case's timeout)."""
    workroot = tmp_path_factory.mktemp("bad_inputs")
    env = corpus.child_env()

    def run(case):
        return corpus.run_case(case, sys.executable, env, workroot, corpus.DEFAULT_MEM_LIMIT,
                               keep=False)
    return run


def _clip(text: str, n: int) -> str:
    text = text.strip()
    return text if len(text) <= n else text[:n] + f" ... [{len(text):,} characters]"


def failure_report(case: dict, result: dict) -> str:
    """What a reader needs to judge a failed case without re-running it."""
    lines = [f"{case['id']}: expected {case['expect']}, got {result['class']}",
             f"  input:   {case['desc']}",
             f"  command: {_clip(result['command'], 300)}",
             f"  exit:    {result['rc']} after {result['elapsed']:.1f} s"]
    if result["note"]:
        lines.append(f"  note:    {_clip(result['note'], 800)}")
    if case.get("file") or case.get("key"):
        lines.append(f"  must name: file {case.get('file') or '-'!r}, "
                     f"key {case.get('key') or '-'!r}")
    lines.append(f"  stderr:  {_clip(result['stderr'], 800) or '(empty)'}")
    out = result["stdout"].split("\n@@RESULT ")[0]
    if out.strip():
        lines.append(f"  stdout:  {_clip(out, 300)}")
    lines.append(f"  re-run:  pytest tests/test_bad_input_corpus.py --corpus={case['id']}")
    return "\n".join(lines)


def test_corpus_case(corpus_case, run_corpus_case, record_property):
    result = run_corpus_case(corpus_case)
    record_property("corpus_class", result["class"])     # in --junitxml, for the counts
    print(f"{corpus_case['id']}: {result['class']} in {result['elapsed']:.1f} s")
    if result["class"] == "UNTESTABLE":
        pytest.skip(f"untestable here: {result['note']}")
    assert result["class"] == corpus_case["expect"], failure_report(corpus_case, result)


# ---------------------------------------------------------------- the data and the sample

def test_every_case_is_well_formed_and_its_files_render():
    assert len(CASES) > 700
    for case in CASES:
        for rel, content in case["files"].items():
            assert isinstance(content.render(), (str, bytes)), (case["id"], rel)
        if case.get("xfail"):
            assert "issue" in case["xfail"], (case["id"], "an xfail names its issue")
        assert case["kind"] in corpus.KINDS and case["expect"] in corpus.EXPECTED_CLASSES


def test_the_default_sample_is_fixed_and_stratified():
    sample = corpus.select_cases(CASES, [])
    assert [c["id"] for c in sample] == [c["id"] for c in corpus.sample_cases(CASES)]
    assert len(sample) == corpus.SAMPLE_SIZE
    assert {c["kind"] for c in sample} == set(corpus.KINDS)
    assert len({c["area"] for c in sample}) == len({c["area"] for c in CASES})
    assert {c["expect"] for c in sample} == set(corpus.EXPECTED_CLASSES)
    assert not any(c.get("slow") for c in sample)


def test_selections():
    assert corpus.select_cases(CASES, ["all"]) == CASES
    picked = corpus.select_cases(CASES, ["csv.", "params.mass_"])
    assert picked and all("csv." in c["id"] or "params.mass_" in c["id"] for c in picked)
    assert corpus.select_cases(CASES, ["no case has this id"]) == []


def test_a_file_spec_that_drifted_from_its_snippet_is_an_error():
    library = {"base": {}, "snippet": {"s": "a = 1\n"}}
    assert corpus.render_content({"snippet": "s", "replace": [["a = 1", "a = 2"]]},
                                 library) == "a = 2\n"
    with pytest.raises(corpus.CorpusDataError, match="not in snippet"):
        corpus.render_content({"snippet": "s", "replace": [["b = 1", "b = 2"]]}, library)
