"""The Gymnasium Env contract, written from Gymnasium's documentation (gymnasium.Env.reset /
step, gymnasium.utils.env_checker's rules, the Taxi-v3 page), since Gymnasium itself cannot
be installed here: reset/step signatures and return types, the observations in the
observation space, seeding reproducibility, truncation at the time limit (not termination),
Taxi's info keys ("prob", "action_mask" as int8), and a program written for Taxi-v3."""
import inspect
import textwrap

import numpy as np
import pytest

import taxirl

GAMES = ["classic", "three"]
OBS_TYPES = ["index", "onehot", "features"]


def check_obs(env, obs):
    assert obs in env.observation_space, f"{obs!r} not in {env.observation_space}"
    if env.obs_type == "index":
        assert isinstance(obs, int)
    else:
        assert isinstance(obs, np.ndarray) and obs.shape == env.observation_space.shape
        assert obs.dtype == env.observation_space.dtype


def check_info(info):
    assert isinstance(info, dict)
    mask = info["action_mask"]
    assert isinstance(mask, np.ndarray) and mask.dtype == np.int8 and mask.shape == (6,)
    assert set(np.unique(mask)) <= {0, 1}
    assert isinstance(info["prob"], float) and 0.0 < info["prob"] <= 1.0


@pytest.mark.parametrize("game", GAMES)
@pytest.mark.parametrize("obs_type", OBS_TYPES)
def test_reset_and_step_return_gymnasium_types(game, obs_type):
    env = taxirl.make(game, rainy=0.8, obs_type=obs_type)
    result = env.reset(seed=1)
    assert isinstance(result, tuple) and len(result) == 2
    obs, info = result
    check_obs(env, obs)
    check_info(info)
    assert info["prob"] == 1.0
    for _ in range(300):
        result = env.step(env.action_space.sample())
        assert isinstance(result, tuple) and len(result) == 5
        obs, reward, terminated, truncated, info = result
        check_obs(env, obs)
        assert isinstance(reward, float) and np.isfinite(reward)
        assert isinstance(terminated, bool) and isinstance(truncated, bool)
        check_info(info)
        if terminated or truncated:
            obs, info = env.reset()
            check_obs(env, obs)


def test_signatures_take_seed_and_options_by_keyword():
    env = taxirl.make("classic")
    parameters = inspect.signature(env.reset).parameters
    assert parameters["seed"].kind == inspect.Parameter.KEYWORD_ONLY
    assert parameters["options"].default is None and parameters["seed"].default is None
    env.reset(seed=3, options=None)
    env.step(0)


def test_spaces_describe_the_game():
    assert taxirl.make("classic").observation_space.n == 500
    assert taxirl.make("three").observation_space.n == 1500
    assert taxirl.make("classic").action_space.n == 6
    assert taxirl.make("classic", obs_type="onehot").observation_space.shape == (500,)
    assert taxirl.make("classic", obs_type="features").observation_space.shape == (19,)
    assert taxirl.make("three", obs_type="features").observation_space.shape == (22,)
    space = taxirl.make("classic").action_space
    assert space.dtype == np.int64 and space.shape == ()
    assert all(space.contains(a) for a in range(6)) and 6 not in space and -1 not in space
    assert 2.0 not in space and np.int32(3) in space


def test_action_space_sample_is_seeded_and_respects_the_mask():
    space = taxirl.make("classic").action_space
    space.seed(5)
    first = [space.sample() for _ in range(20)]
    space.seed(5)
    assert [space.sample() for _ in range(20)] == first
    mask = np.array([0, 0, 1, 0, 1, 0], dtype=np.int8)
    assert {int(space.sample(mask)) for _ in range(200)} == {2, 4}


@pytest.mark.parametrize("game", GAMES)
def test_the_same_seed_gives_the_same_episodes(game):
    def episodes(seed):
        env = taxirl.make(game, rainy=0.8)
        env.action_space.seed(seed)
        trace = [env.reset(seed=seed)[0]]
        for _ in range(1000):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            trace.append((obs, reward, terminated, truncated))
            if terminated or truncated:
                trace.append(env.reset()[0])  # no seed: the stream goes on, reproducibly
        return trace

    assert episodes(8) == episodes(8)
    assert episodes(8) != episodes(9)


def test_reset_with_a_seed_reseeds_and_without_continues():
    env = taxirl.make("three")
    starts = [env.reset(seed=42)[0] for _ in range(3)]
    assert starts[0] == starts[1] == starts[2]
    following = [env.reset()[0] for _ in range(50)]
    assert len(set(following)) > 10
    env.reset(seed=42)
    assert [env.reset()[0] for _ in range(50)] == following


def test_never_seeded_environments_differ():
    # Gymnasium seeds from entropy when reset() has never been given a seed.
    starts = {tuple(taxirl.make("classic").reset()[0] for _ in range(3)) for _ in range(20)}
    assert len(starts) > 1


@pytest.mark.parametrize("game", GAMES)
@pytest.mark.parametrize("limit", [1, 7, 200])
def test_the_time_limit_truncates_and_does_not_terminate(game, limit):
    env = taxirl.make(game, time_limit=limit)
    env.reset(seed=0)
    for step in range(1, limit + 1):
        # Pickup where nobody waits, or North into the border: never a delivery.
        _, _, terminated, truncated, _ = env.step(1)
        assert not terminated
        assert truncated == (step == limit), f"step {step}"
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(1)


def test_a_delivery_terminates_with_the_delivery_reward():
    env = taxirl.make("classic", delivery_reward=15.0)
    policy = taxirl.value_iteration(env)["policy"]
    obs, _ = env.reset(seed=3)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(int(policy[obs]))
        total += reward
        steps += 1
        if terminated or truncated:
            break
    assert terminated and not truncated and reward == pytest.approx(15.0, abs=1e-12)
    assert steps <= 20


def test_the_transition_table_p_is_gymnasiums():
    env = taxirl.make("classic", rainy=0.8)
    P = env.unwrapped.P
    assert len(P) == 500 and all(len(P[s]) == 6 for s in P)
    for s in (0, 123, 499):
        for a in range(6):
            assert sum(p for p, _, _, _ in P[s][a]) == pytest.approx(1.0, abs=1e-12)
            assert all(isinstance(t, bool) for _, _, _, t in P[s][a])


# A Q-learning program as Gymnasium's Taxi-v3 tutorials write it, using only Gymnasium's API;
# the test replaces its first lines, the import and the make, and nothing else.
TAXI_V3_PROGRAM = textwrap.dedent("""
    import gymnasium as gym
    import numpy as np

    env = gym.make("Taxi-v3", render_mode="ansi")
    q = np.zeros((env.observation_space.n, env.action_space.n))
    env.action_space.seed(0)
    rng = np.random.default_rng(0)
    for episode in range(300):
        state, info = env.reset(seed=episode)
        done = False
        while not done:
            if rng.random() < 0.1:
                action = env.action_space.sample(info["action_mask"])
            else:
                action = int(np.argmax(q[state]))
            next_state, reward, terminated, truncated, info = env.step(action)
            q[state, action] += 0.5 * (reward + 0.99 * np.max(q[next_state]) * (not terminated)
                                       - q[state, action])
            state = next_state
            done = terminated or truncated
    frame = env.render()
    env.close()
""")


def test_a_program_written_for_taxi_v3_runs_unchanged():
    program = TAXI_V3_PROGRAM.replace("import gymnasium as gym", "import taxirl as gym")
    program = program.replace('gym.make("Taxi-v3", ', 'gym.make("classic", ')
    assert program.count("\n") == TAXI_V3_PROGRAM.count("\n")
    namespace = {}
    exec(compile(program, "taxi_v3_program", "exec"), namespace)
    assert "Passenger" in namespace["frame"]
    assert np.count_nonzero(namespace["q"]) > 100
