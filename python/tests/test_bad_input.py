"""Bad input is a Python exception with a message that says what was wanted and what came,
never a crash of the interpreter: bad options (ValueError, the library's messages), wrong
dtypes (TypeError) and shapes (ValueError, with the shape expected and the shape given),
out-of-range actions, the order of calls, a closed environment."""
import numpy as np
import pytest

import taxirl


@pytest.mark.parametrize("kwargs,message", [
    ({"game": "four"}, 'game: required "classic" or "three", got \'four\''),
    ({"game": "classic", "rainy": 1.5}, r"rainy: required a probability in \[0, 1\], got 1.5"),
    ({"game": "classic", "rainy": -0.1}, r"rainy: required a probability in \[0, 1\]"),
    ({"game": "three", "time_limit": 0}, "time limit: required at least 1 step, got 0"),
    ({"game": "three", "step_reward": float("nan")}, "rewards: required finite numbers"),
    ({"game": "three", "obs_type": "pixels"}, 'obs_type: required "index", "onehot" or "features"'),
    ({"game": "three", "render_mode": "rgb_array"}, "render_mode: required None"),
])
def test_bad_options_are_value_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        taxirl.make(**kwargs)


def test_bad_option_types_are_type_errors():
    with pytest.raises(TypeError, match="rainy: required None, a bool or a probability"):
        taxirl.make("classic", rainy="yes")
    with pytest.raises(TypeError, match="time_limit: required an integer"):
        taxirl.make("classic", time_limit=2.5)


def test_actions_out_of_range_or_not_integers():
    env = taxirl.make("classic")
    env.reset(seed=0)
    for action in (6, -1, 2**70):
        with pytest.raises(ValueError, match=r"action: required an integer in \[0, 6\), got"):
            env.step(action)
    for action in (1.0, "1", None, np.array([1, 2])):
        with pytest.raises(TypeError, match=r"action: required an integer in \[0, 6\), got"):
            env.step(action)
    env.step(np.int64(2))  # numpy integers are integers
    env.step(np.array(3))


def test_calls_out_of_order():
    env = taxirl.make("three")
    with pytest.raises(RuntimeError, match=r"call reset\(\) before the first step"):
        env.step(0)
    with pytest.raises(RuntimeError, match="call reset"):
        env.render()
    env.reset(seed=0)
    env.close()
    env.close()  # idempotent, as Gymnasium's
    for call in (lambda: env.step(0), lambda: env.reset(), env.render):
        with pytest.raises(RuntimeError, match="the environment is closed"):
            call()


def test_bad_seeds_and_options():
    env = taxirl.make("classic")
    with pytest.raises(ValueError, match=r"seed: required an integer in \[0, 2\^64\), got -1"):
        env.reset(seed=-1)
    with pytest.raises(TypeError, match="seed: required None or an integer, got 1.5"):
        env.reset(seed=1.5)
    with pytest.raises(ValueError, match=r'options\["state"\]: required a state in \[0, 500\), got 500'):
        env.reset(seed=0, options={"state": 500})
    with pytest.raises(ValueError, match='options: required the key "state" only'):
        env.reset(seed=0, options={"start": 3})


def test_vector_actions_of_the_wrong_shape_dtype_or_range():
    vec = taxirl.vector("classic", 4, seed=0)
    with pytest.raises(RuntimeError, match="call reset"):
        vec.step(np.zeros(4, dtype=np.int64))
    vec.reset()
    with pytest.raises(ValueError, match=r"actions: required shape \(4,\), got \(3,\)"):
        vec.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match=r"actions: required shape \(4,\), got \(4, 1\)"):
        vec.step(np.zeros((4, 1), dtype=np.int64))
    with pytest.raises(TypeError, match="actions: required an integer array, got dtype float64"):
        vec.step(np.zeros(4))
    before = vec.states
    with pytest.raises(ValueError, match=r"actions\[2\]: required an action in \[0, 6\), got 6"):
        vec.step(np.array([0, 0, 6, 0]))
    np.testing.assert_array_equal(vec.states, before)  # nothing moved
    with pytest.raises(ValueError, match="seed: required an integer or 4 seeds, got 2"):
        vec.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="num_envs: required at least 1, got 0"):
        taxirl.vector("classic", 0)
    vec.close()
    with pytest.raises(RuntimeError, match="the environment is closed"):
        vec.step(np.zeros(4, dtype=np.int64))


def test_score_refuses_bad_policies():
    with pytest.raises(ValueError, match=r"policy: required shape \(500,\) or \(1500,\).*got \(499,\)"):
        taxirl.score(np.zeros(499, dtype=np.int64))
    with pytest.raises(ValueError, match=r"policy: required shape \(1500,\), got \(500,\)"):
        taxirl.score(np.zeros(500, dtype=np.int64), game="three")
    with pytest.raises(ValueError, match=r"policy: required shape \(500, 6\), got \(500, 5\)"):
        taxirl.score(np.zeros((500, 5)), game="classic")
    with pytest.raises(TypeError, match="policy: required an integer array, got dtype float64"):
        taxirl.score(np.zeros(500))
    with pytest.raises(TypeError, match="policy: required a float array of action probabilities"):
        taxirl.score(np.zeros((500, 6), dtype=np.int64))
    with pytest.raises(ValueError, match=r"policy\[7\]: required an action in \[0, 6\), got 9"):
        policy = np.zeros(500, dtype=np.int64)
        policy[7] = 9
        taxirl.score(policy)
    with pytest.raises(ValueError, match=r"policy\[0\]: required probabilities summing to 1, got a sum of 0"):
        taxirl.score(np.zeros((500, 6)))
    bad = np.full((500, 6), 1 / 6)
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match=r"policy\[3, 0\]: required a probability >= 0"):
        taxirl.score(bad)
    with pytest.raises(ValueError, match=r"gamma: required a discount in \(0, 1\), got 1"):
        taxirl.score(np.zeros(500, dtype=np.int64), gamma=1.0)
    with pytest.raises(ValueError, match="policy: required shape"):
        taxirl.score(np.zeros((500, 6, 1)), game="classic")


def test_solver_options_are_checked():
    model = taxirl.model("classic")
    with pytest.raises(ValueError, match="gamma"):
        taxirl.value_iteration(model, gamma=1.5)
    with pytest.raises(ValueError, match='evaluation: required "exact" or "iterative"'):
        taxirl.policy_iteration(model, evaluation="guess")
    with pytest.raises(RuntimeError):
        taxirl.value_iteration(model, max_iterations=2)
    with pytest.raises(TypeError, match="model: required a taxirl.Model"):
        taxirl.value_iteration("classic")


def test_every_integer_dtype_is_converted_or_refused():
    # numpy will not cast uint64 to int64 on its own; valid values are taken, others refused.
    for dtype in (np.uint8, np.uint16, np.uint32, np.uint64, np.int8, np.int16, np.int32):
        vec = taxirl.vector("classic", 4, seed=0)
        vec.reset()
        vec.step(np.array([0, 1, 2, 3], dtype=dtype))
        assert taxirl.score(np.zeros(500, dtype=dtype))["score"] < 0  # always south: never delivers
    vec = taxirl.vector("classic", 4, seed=0)
    vec.reset()
    with pytest.raises(TypeError, match=r"actions: required integers in \[.*\], got dtype uint64 with values outside"):
        vec.step(np.array([0, 1, 2, 2**64 - 1], dtype=np.uint64))
    with pytest.raises(TypeError, match="policy: required integers in"):
        taxirl.score(np.full(500, 2**63, dtype=np.uint64))
