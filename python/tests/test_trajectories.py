"""The Python environment plays the C++ simulator's trajectories: for the same seed and the
same actions, the same states, rewards, flags, masks and frames, for every game and rainy
setting (the C++ side is the program taxirl_trajectory_reference, built from
python/tests/trajectory_reference.cc); and on dry roads every step obeys an independent
Python reading of the rules of SPEC 1-2 (reference_rules.py)."""
import numpy as np
import pytest

import reference_rules as rules
import taxirl
from conftest import run_program

SETTINGS = [("classic", None), ("classic", 0.8), ("three", None), ("three", 0.8)]
STEPS = 4000


def mask_bits(mask) -> str:
    return "".join(str(int(m)) for m in mask)


def play(game, rainy, seed, steps, rng):
    """Plays `steps` steps, mostly optimal (so that episodes end by delivery as well as by
    the time limit), resetting after each end; returns the actions and the lines the C++
    program prints for them."""
    env = taxirl.make(game, rainy=rainy)
    policy = taxirl.value_iteration(env)["policy"]
    obs, info = env.reset(seed=seed)
    lines = [("reset", obs, mask_bits(info["action_mask"]))]
    actions = []
    for step in range(steps):
        # Mostly optimal for the first half (deliveries), uniformly random after (truncations).
        optimal_share = 0.8 if step < steps // 2 else 0.0
        action = int(policy[obs]) if rng.random() < optimal_share else int(rng.integers(6))
        actions.append(action)
        obs, reward, terminated, truncated, info = env.step(action)
        lines.append(("step", obs, reward, int(terminated), int(truncated),
                      mask_bits(info["action_mask"])))
        if terminated or truncated:
            obs, info = env.reset()
            lines.append(("reset", obs, mask_bits(info["action_mask"])))
    return actions, lines


def parse(output):
    lines = []
    for line in output.splitlines():
        kind, *fields = line.split()
        if kind == "reset":
            lines.append(("reset", int(fields[0]), fields[1]))
        else:
            lines.append(("step", int(fields[0]), float(fields[1]), int(fields[2]),
                          int(fields[3]), fields[4]))
    return lines


@pytest.mark.parametrize("game,rainy", SETTINGS)
def test_same_trajectory_as_the_cpp_simulator(game, rainy, reference_program):
    seed = 20261216
    actions, python_lines = play(game, rainy, seed, STEPS, np.random.default_rng(7))
    p = "1" if rainy is None else str(rainy)
    cpp_lines = parse(run_program([reference_program, game, p, seed], " ".join(map(str, actions))))
    assert len(cpp_lines) == len(python_lines)
    for i, (ours, theirs) in enumerate(zip(python_lines, cpp_lines)):
        assert ours[0] == theirs[0] and ours[1] == theirs[1], f"line {i}: {ours} != {theirs}"
        assert ours[-1] == theirs[-1], f"line {i}: mask {ours} != {theirs}"
        if ours[0] == "step":
            assert ours[2] == pytest.approx(theirs[2], abs=1e-12), f"line {i}"
            assert ours[3:5] == theirs[3:5], f"line {i}: flags {ours} != {theirs}"
    ends = [line for line in python_lines if line[0] == "step" and line[3]]
    truncations = [line for line in python_lines if line[0] == "step" and line[4]]
    assert ends, "the trajectory should include deliveries that end the game"
    assert truncations, "the trajectory should include truncations at the time limit"


@pytest.mark.parametrize("game", ["classic", "three"])
def test_dry_steps_follow_the_rules_of_the_spec(game):
    env = taxirl.make(game)
    rng = np.random.default_rng(3)
    policy = taxirl.value_iteration(env)["policy"]
    obs, info = env.reset(seed=5)
    assert obs in rules.start_states()
    deliveries = 0
    for _ in range(20000):
        assert list(info["action_mask"]) == rules.action_mask(obs)
        action = int(policy[obs]) if rng.random() < 0.5 else int(rng.integers(6))
        expected_next, expected_reward, expected_terminal = rules.dry_step(obs, action, game == "three")
        nxt, reward, terminated, truncated, info = env.step(action)
        assert reward == pytest.approx(expected_reward, abs=1e-12)
        assert terminated == expected_terminal
        if expected_next is None:
            assert rules.respawn_ok(obs, nxt), f"{rules.decode(obs)} -> {rules.decode(nxt)}"
            deliveries += 1
        else:
            assert nxt == expected_next, f"{rules.decode(obs)} action {action}"
        assert info["prob"] == pytest.approx(1 / 12 if expected_next is None else 1.0, abs=1e-12)
        obs = nxt
        if terminated or truncated:
            obs, info = env.reset()
            assert obs in rules.start_states()
    assert deliveries > 0 or game == "classic"


@pytest.mark.parametrize("game", ["classic", "three"])
def test_dry_model_is_the_rules_of_the_spec(game):
    model = taxirl.make(game).model()
    offsets, nxt = model.offsets, model.next_states
    for s in range(model.num_states):
        assert list(model.action_masks[s].astype(int)) == rules.action_mask(s)
        for a in range(6):
            outcomes = range(offsets[s * 6 + a], offsets[s * 6 + a + 1])
            expected_next, expected_reward, expected_terminal = rules.dry_step(s, a, game == "three")
            if expected_next is None:
                assert len(outcomes) == 12
                assert all(rules.respawn_ok(s, nxt[i]) for i in outcomes)
            else:
                assert len(outcomes) == 1
                i = outcomes[0]
                assert (nxt[i], model.terminals[i]) == (expected_next, expected_terminal)
                assert model.rewards[i] == pytest.approx(expected_reward, abs=1e-12)
    starts = np.flatnonzero(model.start_probabilities)
    assert sorted(starts.tolist()) == rules.start_states()


@pytest.mark.parametrize("game,rainy", SETTINGS)
def test_render_is_the_terminal_renderers_frame(game, rainy, reference_program):
    rng = np.random.default_rng(11)
    actions = [int(a) for a in rng.integers(6, size=250)]
    p = "1" if rainy is None else str(rainy)
    output = run_program([reference_program, game, p, 99, "--frames"], " ".join(map(str, actions)))
    frames = [block.split("\n", 1)[1] for block in output.split("end\n")[:-1]]
    env = taxirl.make(game, rainy=rainy, render_mode="ansi")
    env.reset(seed=99)
    ours = [env.render()]
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        ours.append(env.render())
        if terminated or truncated:
            env.reset()
            ours.append(env.render())
    assert ours == frames


def test_render_snapshot_of_a_start_state():
    # The first snapshot of tests/common/game/render_test.cc: taxi at (2, 1), passenger at R, bound for G.
    env = taxirl.make("classic")
    env.reset(seed=0, options={"state": rules.encode(2, 1, 0, 1)})
    assert env.render() == ("+-------------------+\n"
                            "|*R*:   |   :   :(G)|\n"
                            "|   :   |   :   :   |\n"
                            "|   :[ ]:   :   :   |\n"
                            "|   |   :   |   :   |\n"
                            "| Y |   :   | B :   |\n"
                            "+-------------------+\n"
                            "Passenger: waiting at R   Destination: G\n"
                            "Step 0   Last action: none   Return: 0\n"
                            "[ ] taxi   { } taxi with passenger   * * passenger   ( ) destination\n")


@pytest.mark.parametrize("game", ["classic", "three"])
def test_encodings_describe_the_state(game):
    envs = {t: taxirl.make(game, rainy=0.8, obs_type=t) for t in ("index", "onehot", "features")}
    obs = {t: env.reset(seed=4)[0] for t, env in envs.items()}
    rng = np.random.default_rng(2)
    for _ in range(3000):
        state = obs["index"]
        onehot, features = obs["onehot"], obs["features"]
        assert onehot.dtype == np.int8 and features.dtype == np.int8
        assert onehot.sum() == 1 and onehot[state] == 1
        row, col, passenger, destination, delivered = rules.decode(state)
        active = [row, 5 + col, 10 + passenger, 15 + destination]
        if game == "three":
            active.append(19 + delivered)
        assert np.flatnonzero(features).tolist() == active
        action = int(rng.integers(6))
        results = {t: env.step(action) for t, env in envs.items()}
        obs = {t: r[0] for t, r in results.items()}
        if results["index"][2] or results["index"][3]:
            obs = {t: env.reset()[0] for t, env in envs.items()}
