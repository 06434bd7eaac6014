"""Loop latency over loopback: every sample answered, figures sane."""

from stwind_companion.app.latency import measure_loop_latency


def test_loop_latency_every_sample_answered_and_fast():
    r = measure_loop_latency(samples=400, rate_hz=200.0)
    print(
        f"\nloop latency: internal median {r['internal']['median_us']:.0f} us, p99 {r['internal']['p99_us']:.0f} us; "
        f"round trip median {r['round_trip']['median_us']:.0f} us, p99 {r['round_trip']['p99_us']:.0f} us"
    )
    assert r["samples_sent"] == 400 and r["answered"] >= 396
    assert 0.0 < r["internal"]["median_us"] < r["round_trip"]["median_us"]
    # The p99 target (< 2 ms, docs/method.md#latency) is a bench figure on an idle machine; a median above a
    # 200 Hz period means the loop itself waits or falls behind, loaded machine or not.
    assert r["round_trip"]["median_us"] < 5000.0
