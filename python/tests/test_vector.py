"""The vector environment against N single environments: environment i of
vector(seed=s) plays as make() reset with seed s + i, with Gymnasium's next-step
auto-reset (the step after an episode's end resets it: reward 0, flags false, action
ignored); and its arrays' shapes, dtypes and copy semantics."""
import gc

import numpy as np
import pytest

import taxirl

SETTINGS = [("classic", None), ("classic", 0.8), ("three", None), ("three", 0.8)]


@pytest.mark.parametrize("game,rainy", SETTINGS)
@pytest.mark.parametrize("obs_type", ["index", "onehot", "features"])
@pytest.mark.parametrize("copy", [True, False])
def test_vector_env_is_n_single_envs_with_next_step_autoreset(game, rainy, obs_type, copy):
    n, seed = 5, 300
    vec = taxirl.vector(game, n, seed=seed, rainy=rainy, obs_type=obs_type, copy=copy)
    singles = [taxirl.make(game, rainy=rainy, obs_type=obs_type) for _ in range(n)]
    obs, info = vec.reset()
    expected = [env.reset(seed=seed + i) for i, env in enumerate(singles)]
    for i in range(n):
        np.testing.assert_array_equal(obs[i], expected[i][0])
        np.testing.assert_array_equal(info["action_mask"][i], expected[i][1]["action_mask"].astype(bool))
    ended = [False] * n
    rng = np.random.default_rng(1)
    # A short time limit would hide nothing: the default 200 steps, so that random play
    # ends episodes by the limit; the index game also sees deliveries through the mask.
    autoresets = 0
    for _ in range(1500):
        actions = rng.integers(6, size=n)
        obs, rewards, terminated, truncated, info = vec.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:
                want_obs, want_info = env.reset()
                want = (want_obs, 0.0, False, False, want_info)
                autoresets += 1
            else:
                want = env.step(int(actions[i]))
            np.testing.assert_array_equal(obs[i], want[0])
            assert rewards[i] == pytest.approx(want[1], abs=1e-12)
            assert (bool(terminated[i]), bool(truncated[i])) == (want[2], want[3])
            np.testing.assert_array_equal(info["action_mask"][i], want[4]["action_mask"].astype(bool))
            ended[i] = want[2] or want[3]
    assert autoresets >= n
    np.testing.assert_array_equal(vec.states, [env.state for env in singles])


def test_array_types_and_shapes():
    vec = taxirl.vector("three", 4, seed=0, obs_type="features")
    obs, info = vec.reset()
    assert obs.shape == (4, 22) and obs.dtype == np.int8
    assert info["action_mask"].shape == (4, 6) and info["action_mask"].dtype == np.bool_
    assert info["_action_mask"].all()
    obs, rewards, terminated, truncated, info = vec.step(np.zeros(4, dtype=np.int64))
    assert rewards.dtype == np.float64 and rewards.shape == (4,)
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert obs in vec.observation_space
    assert vec.single_observation_space.shape == (22,)
    index = taxirl.vector("classic", 3, seed=0)
    obs, _ = index.reset()
    assert obs.dtype == np.int64 and obs.shape == (3,) and obs in index.observation_space
    assert index.action_space.sample().shape == (3,)


def test_copy_false_returns_the_same_read_only_buffers():
    vec = taxirl.vector("classic", 8, seed=0, copy=False)
    obs0, info0 = vec.reset()
    obs1, rewards, _, _, info = vec.step(np.full(8, 1))
    assert obs1 is obs0 and info is info0, "the same buffers every call"
    np.testing.assert_array_equal(obs0, vec.states)  # overwritten by the step
    assert not obs1.flags.writeable and not rewards.flags.writeable
    with pytest.raises(ValueError):
        obs1[0] = 3


def test_copy_true_returns_new_arrays():
    vec = taxirl.vector("classic", 8, seed=0)
    obs0, _ = vec.reset()
    kept = obs0.copy()
    obs1, *_ = vec.step(np.full(8, 1))
    assert obs1 is not obs0
    np.testing.assert_array_equal(obs0, kept)


def test_actions_in_other_integer_dtypes_and_lists():
    a = taxirl.vector("classic", 3, seed=4)
    b = taxirl.vector("classic", 3, seed=4)
    a.reset(), b.reset()
    for actions in ([0, 1, 2], np.array([3, 4, 5], dtype=np.int8), np.array([1, 1, 0], dtype=np.uint32)):
        ra, rb = a.step(np.asarray(actions, dtype=np.int64)), b.step(actions)
        for x, y in zip(ra[:4], rb[:4]):
            np.testing.assert_array_equal(x, y)


def test_reset_with_a_list_of_seeds():
    vec = taxirl.vector("three", 3)
    obs, _ = vec.reset(seed=[7, 8, 9])
    assert obs.tolist() == [taxirl.make("three").reset(seed=s)[0] for s in (7, 8, 9)]


def test_buffers_kept_after_the_environment_is_gone_stay_valid():
    vec = taxirl.vector("three", 64, seed=0, obs_type="onehot", copy=False)
    obs, info = vec.reset()
    expected = obs.copy()
    del vec
    gc.collect()
    np.testing.assert_array_equal(obs, expected)
    assert info["action_mask"].shape == (64, 6)


@pytest.mark.parametrize("game,rainy", SETTINGS)
@pytest.mark.parametrize("obs_type", ["index", "features"])
@pytest.mark.parametrize("copy", [True, False])
def test_same_step_autoreset_is_n_single_envs_reset_at_once(game, rainy, obs_type, copy):
    n, seed = 4, 77
    vec = taxirl.vector(game, n, seed=seed, rainy=rainy, obs_type=obs_type, copy=copy,
                        autoreset_mode="same_step")
    assert vec.autoreset_mode == "same_step" and vec.metadata["autoreset_mode"] == "SameStep"
    singles = [taxirl.make(game, rainy=rainy, obs_type=obs_type) for _ in range(n)]
    obs, _ = vec.reset()
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed + i)[0])
    rng = np.random.default_rng(5)
    endings = 0
    for _ in range(1200):
        actions = rng.integers(6, size=n)
        obs, rewards, terminated, truncated, info = vec.step(actions)
        for i, env in enumerate(singles):
            want_obs, want_reward, want_terminated, want_truncated, want_info = env.step(int(actions[i]))
            assert rewards[i] == pytest.approx(want_reward, abs=1e-12)
            assert (bool(terminated[i]), bool(truncated[i])) == (want_terminated, want_truncated)
            ended = want_terminated or want_truncated
            assert bool(info["_final_obs"][i]) == ended
            if ended:
                np.testing.assert_array_equal(info["final_obs"][i], want_obs)
                want_obs, want_info = env.reset()
                endings += 1
            np.testing.assert_array_equal(obs[i], want_obs)
            np.testing.assert_array_equal(info["action_mask"][i], want_info["action_mask"].astype(bool))
    assert endings >= n


def test_next_step_is_the_default_and_a_bad_mode_is_refused():
    vec = taxirl.vector("classic", 2)
    assert vec.autoreset_mode == "next_step" and vec.metadata["autoreset_mode"] == "NextStep"
    assert "final_obs" not in vec.reset(seed=0)[1]
    with pytest.raises(ValueError, match='autoreset_mode: required "next_step" or "same_step"'):
        taxirl.vector("classic", 2, autoreset_mode="never")
