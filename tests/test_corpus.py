"""A small seeded sample of the bad-input corpus (tests/corpus.py) runs in CI: every case is
handled (one line, exit code 2, or a warning), none ends in a traceback, a hang, accepted
nonsense or a wrong result with exit code 0. The whole corpus: benchmarks/bad_input_corpus.py."""

import pytest
from corpus import KINDS, cases, run_case

SAMPLE = cases(seed=0, per_kind=2)


def test_the_sample_covers_every_kind():
    assert {case.kind for case in SAMPLE} == set(KINDS)


@pytest.mark.parametrize("case", SAMPLE, ids=[f"{c.kind}: {c.name}" for c in SAMPLE])
def test_a_bad_input_is_handled(case, tmp_path):
    outcome, detail = run_case(case, tmp_path / "case")
    assert outcome == "handled", detail
