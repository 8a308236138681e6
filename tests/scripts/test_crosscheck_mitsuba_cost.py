"""The statistics of scripts/crosscheck_mitsuba_cost.py on synthetic images whose answer is known (numpy only).

A 'render' at N samples is the true image μ plus Gaussian noise of per-pixel relative standard deviation
s_i · N^−α: the p90 relative error the script infers from two such renders, its decay exponent, the sample count it
extrapolates to and the cost fit are checked against the values the construction fixes.
"""
import math
import os
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
import crosscheck_mitsuba_cost as cost  # noqa: E402

P90_OF_ABS_NORMAL = 1.6448536269514722  # the 0.95 quantile of N(0, 1): P(|Z| ≤ z) = 0.9


def scene(rng, pixels=200_000):
    mu = rng.uniform(0.5, 2.0, pixels)
    spread = rng.uniform(0.5, 2.0, pixels)  # per-pixel relative noise at one sample
    return mu, spread


def render(rng, mu, spread, n, alpha=0.5):
    return mu * (1.0 + spread * n ** -alpha * rng.standard_normal(mu.shape))


class NoiseFromTwoSeeds(unittest.TestCase):
    def test_constant_relative_noise_gives_the_normal_quantile(self):
        rng = np.random.default_rng(1)
        mu = rng.uniform(0.5, 2.0, 200_000)
        counted = np.ones_like(mu, dtype=bool)
        a, b = (mu * (1 + 0.2 * rng.standard_normal(mu.shape)) for _ in range(2))
        p = cost.noise_percentile(a, b, mu, counted)
        self.assertAlmostEqual(p / (0.2 * P90_OF_ABS_NORMAL), 1.0, delta=0.01)

    def test_matches_the_true_error_of_one_render(self):
        rng = np.random.default_rng(2)
        mu, spread = scene(rng)
        counted = np.ones_like(mu, dtype=bool)
        a, b, c = (render(rng, mu, spread, 256) for _ in range(3))
        truth = cost.relative_error_percentile(c, mu, counted)
        self.assertAlmostEqual(cost.noise_percentile(a, b, mu, counted) / truth, 1.0, delta=0.015)
        # With the two renders' own mean as the denominator (the script's μ̂) it barely moves.
        self.assertAlmostEqual(cost.noise_percentile(a, b, (a + b) / 2, counted) / truth, 1.0, delta=0.02)


class Extrapolation(unittest.TestCase):
    def check(self, alpha):
        rng = np.random.default_rng(3)
        mu, spread = scene(rng)
        counted = np.ones_like(mu, dtype=bool)
        n0, n1 = 256, 1024
        p = {n: cost.noise_percentile(render(rng, mu, spread, n, alpha), render(rng, mu, spread, n, alpha), mu,
                                      counted) for n in (n0, n1)}
        measured = cost.decay_exponent(n0, p[n0], n1, p[n1])
        self.assertAlmostEqual(measured, alpha, delta=0.01)
        # The spp at which one render's true p90 is 0.5 %, from the two seeds at n1, against a render there.
        n_star = cost.spp_for(n1, p[n1], 0.005, measured)
        true_at_star = cost.relative_error_percentile(render(rng, mu, spread, n_star, alpha), mu, counted)
        self.assertAlmostEqual(true_at_star / 0.005, 1.0, delta=0.03)
        return n_star

    def test_independent_samples(self):
        # p90 at N = 1 is 1.645 · the p90-ish spread: N* ≈ (p90(1) / 0.005)², some 10⁵ samples.
        self.assertGreater(self.check(0.5), 1e5)

    def test_stratified_samples_decay_faster(self):
        self.assertLess(self.check(0.75), 1e5)

    def test_spp_for_inverts_the_power_law(self):
        self.assertAlmostEqual(cost.spp_for(1024, 0.02, 0.02 * (1024 / 65536) ** 0.5), 65536, delta=1e-6)
        self.assertAlmostEqual(cost.spp_for(1024, 0.02, 0.02 * (1024 / 8192) ** 0.7, 0.7), 8192, delta=1e-6)


class Cost(unittest.TestCase):
    def test_linear_fit_recovers_start_up_and_per_sample_cost(self):
        a, b = cost.linear_cost(256, 1.5 + 0.02 * 256, 1024, 1.5 + 0.02 * 1024)
        self.assertAlmostEqual(a, 1.5, places=9)
        self.assertAlmostEqual(b, 0.02, places=12)

    def test_the_cheapest_setting_that_reaches_the_target(self):
        rows = [{"rsmSize": 64, "p90": 0.009, "cpuSeconds": 2.0}, {"rsmSize": 128, "p90": 0.004, "cpuSeconds": 9.0},
                {"rsmSize": 192, "p90": 0.003, "cpuSeconds": 20.0}]
        self.assertEqual(cost.cheapest_reaching(rows, 0.005)["rsmSize"], 128)
        self.assertEqual(cost.cheapest_reaching(rows, 0.0035)["rsmSize"], 192)
        self.assertIsNone(cost.cheapest_reaching(rows, 0.001))


class CountedPixels(unittest.TestCase):
    def test_background_and_unlit_pixels_do_not_count(self):
        conv = np.array([[1.0, 2.0, 0.0], [1e-6, 3.0, 5.0]])
        valid = np.array([[True, True, True], [True, True, False]])
        counted = cost.counted_pixels(conv, valid, floor=1e-3)
        self.assertEqual(counted.tolist(), [[True, True, False], [False, True, False]])
        est = conv * np.array([[1.01, 0.98, 7.0], [9.0, 1.03, 9.0]])
        # Counted errors 1 %, 2 %, 3 %: the median is 2 %.
        self.assertAlmostEqual(cost.relative_error_percentile(est, conv, counted, 50), 0.02, places=12)


if __name__ == "__main__":
    unittest.main()
