"""What a sweep's progress bar says about a slow language model: the calls it answered."""

from qlap_cli.progress import SweepProgress
from qlap_cli.sweep.results import model_calls


def reading(att, pref):
    return {"trace": {"attention": {"attempts": att}, "preference": {"attempts": pref}}}


def test_model_calls_count_attempts_not_cached_replies():
    # A retried LM_att (2 attempts), a cached LM_pref (0), then two first-try calls.
    assert model_calls([reading(2, 0), reading(1, 1)]) == 4
    # The mock records reasons, not attempts: no calls.
    assert model_calls([{"trace": {"attention": {"reason": "cone"}}}]) == 0
    assert model_calls([]) == 0
    # pHRI reads no words: its corrections have no reading.
    assert model_calls([None, None]) == 0


def test_the_rate_is_calls_per_minute_once_a_model_answers():
    bar = SweepProgress(total=4)
    bar.ran = 2
    assert bar.rate(elapsed=4.0) == "0.5 episodes/s"
    bar.calls = 12
    assert bar.rate(elapsed=240.0) == "12 model calls, 3.0 calls/min"
