"""The model as numpy arrays, the solvers on it, and the exact score: against the C++ CLI
(`taxi solve --json` scores the greedy policy it writes with --out, with the same scorer
as `taxi eval`) and against Monte Carlo estimates on the Python environment (within 4
standard errors)."""
import csv
import json

import numpy as np
import pytest

import taxirl
from conftest import run_program

SETTINGS = [("classic", None), ("classic", 0.8), ("three", None), ("three", 0.8)]


@pytest.mark.parametrize("game,rainy", SETTINGS)
def test_model_arrays_are_a_distribution_per_state_and_action(game, rainy):
    model = taxirl.model(game, rainy=rainy)
    n = model.num_states
    assert n == (500 if game == "classic" else 1500) and model.num_actions == 6
    offsets = model.offsets
    assert offsets.shape == (n * 6 + 1,) and offsets[0] == 0 and np.all(np.diff(offsets) >= 1)
    m = offsets[-1]
    for array in (model.probabilities, model.next_states, model.rewards, model.terminals):
        assert array.shape == (m,) and not array.flags.writeable
    assert model.terminals.dtype == np.bool_ and model.action_masks.shape == (n, 6)
    sums = np.add.reduceat(model.probabilities, offsets[:-1])
    np.testing.assert_allclose(sums, 1.0, atol=1e-12)
    assert np.all((model.next_states >= 0) & (model.next_states < n))
    assert model.start_probabilities.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.count_nonzero(model.start_probabilities) == 300


def test_model_views_outlive_the_model_object():
    probabilities = taxirl.model("three").probabilities
    assert probabilities.sum() == pytest.approx(1500 * 6, abs=1e-9)


@pytest.mark.parametrize("game,optimal", [("classic", 7.93), ("three", 23.18)])
def test_solvers_find_the_optimal_policy(game, optimal):
    env = taxirl.make(game)
    vi = taxirl.value_iteration(env, gamma=0.99)
    pi = taxirl.policy_iteration(env.model(), gamma=0.99)
    assert vi["bellman_residual"] < 1e-8 and vi["iterations"] > 1
    np.testing.assert_allclose(vi["values"], pi["values"], atol=1e-6)
    np.testing.assert_array_equal(vi["policy"], pi["policy"])
    # Bellman equation by hand on the model's arrays: V(s) = max_a sum p (r + gamma V(s')).
    model = env.model()
    v = vi["values"]
    target = model.probabilities * (model.rewards + 0.99 * v[model.next_states] * ~model.terminals)
    q = np.add.reduceat(target, model.offsets[:-1]).reshape(-1, 6)
    np.testing.assert_allclose(q.max(axis=1), v, atol=1e-8)
    report = taxirl.score(vi["policy"], game=game)
    assert report["score"] == pytest.approx(optimal, abs=0.005)
    assert report["optimal_score"] == pytest.approx(report["score"], abs=1e-9)
    assert report["solved"] and report["optimal_action_share"] == pytest.approx(1.0, abs=1e-12)
    assert set(report) == {"game", "gamma", "score", "optimal_score", "gap",
                           "optimal_action_share", "solved"}


@pytest.mark.parametrize("game,random_score", [("classic", -771), ("three", -784)])
def test_the_uniform_policy_scores_as_the_spec_says(game, random_score):
    n = 500 if game == "classic" else 1500
    report = taxirl.score(np.full((n, 6), 1 / 6))
    assert report["game"] == game
    assert report["score"] == pytest.approx(random_score, abs=1.0)
    assert not report["solved"] and report["gap"] > 700


@pytest.mark.parametrize("game,rainy", SETTINGS)
def test_score_is_the_cli_score_of_the_same_policy(game, rainy, taxi_program, tmp_path):
    policy_file = tmp_path / "policy.csv"
    args = [taxi_program, "solve", "--algo", "q-learning", "--game", game, "--seed", 5,
            "--max-steps", 30000, "--keep-going", "--json", "--quiet", "--out", policy_file]
    if rainy is not None:
        args += ["--rainy", rainy]
    cli = json.loads(run_program(args))
    with open(policy_file) as f:
        actions = np.array([int(row["action"]) for row in csv.DictReader(f)])
    ours = taxirl.score(actions, game=game, rainy=rainy, gamma=cli["gamma"])
    assert not cli["solved"], "a short run, so that the policy scored is not the optimum"
    for key in ("score", "optimal_score", "gap", "optimal_action_share"):
        assert ours[key] == pytest.approx(cli[key], abs=1e-9), key
    assert ours["solved"] == cli["solved"]


def sampled_returns(env, choose, episodes, seed):
    returns = np.empty(episodes)
    obs, _ = env.reset(seed=seed)
    for episode in range(episodes):
        total = 0.0
        while True:
            obs, reward, terminated, truncated, _ = env.step(choose(obs))
            total += reward
            if terminated or truncated:
                break
        returns[episode] = total
        obs, _ = env.reset()
    return returns


@pytest.mark.parametrize("game,rainy", SETTINGS)
def test_score_agrees_with_monte_carlo(game, rainy):
    env = taxirl.make(game, rainy=rainy)
    n = env.observation_space.n
    greedy = taxirl.value_iteration(env)["policy"]
    # A stochastic policy: optimal with 0.9, uniform otherwise.
    probabilities = np.full((n, 6), 0.1 / 6)
    probabilities[np.arange(n), greedy] += 0.9
    rng = np.random.default_rng(17)
    cumulative = probabilities.cumsum(axis=1)
    choose = lambda s: int(np.searchsorted(cumulative[s], rng.random() * cumulative[s, -1], side="right"))
    returns = sampled_returns(env, choose, 3000, seed=23)
    exact = taxirl.score(probabilities, game=game, rainy=rainy)["score"]
    standard_error = returns.std(ddof=1) / np.sqrt(returns.size)
    assert abs(returns.mean() - exact) < 4 * standard_error, (returns.mean(), exact, standard_error)
    # A deterministic policy that is not optimal: Pickup replaced by South somewhere.
    broken = greedy.copy()
    broken[:: 7] = 0
    returns = sampled_returns(env, lambda s: int(broken[s]), 2000, seed=29)
    exact = taxirl.score(broken, game=game, rainy=rainy)["score"]
    standard_error = max(returns.std(ddof=1) / np.sqrt(returns.size), 1e-9)
    assert abs(returns.mean() - exact) < 4 * standard_error + 1e-9, (returns.mean(), exact)


def test_stochastic_and_deterministic_scores_agree_on_a_deterministic_policy():
    greedy = taxirl.value_iteration(taxirl.model("three", rainy=0.8))["policy"]
    one_hot = np.eye(6)[greedy]
    a = taxirl.score(greedy, rainy=0.8)
    b = taxirl.score(one_hot, rainy=0.8)
    for key in ("score", "gap", "optimal_action_share"):
        assert a[key] == pytest.approx(b[key], abs=1e-9)


def test_optimal_q_is_the_scorers():
    q = taxirl.optimal_q("classic")
    v = taxirl.value_iteration(taxirl.model("classic"), tolerance=1e-12)["values"]
    np.testing.assert_allclose(q.max(axis=1), v, atol=1e-8)
