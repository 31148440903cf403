"""taxirl for Python: Taxi World (SPEC 1-3) with Gymnasium's API, a vector environment, the
full model, the tabular solvers and the exact score of a policy (SPEC 4). The C++ engine
does the work (the extension module taxirl._taxirl). "SPEC N" is section N of docs/SPEC.md,
the project's specification, in the taxirl source repository.

    import taxirl
    env = taxirl.make("three")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample(info["action_mask"]))
    print(taxirl.score(taxirl.value_iteration(env)["policy"]))
"""
from . import spaces
from ._taxirl import GameConfig
from .env import TaxiEnv, make
from .exact import Model, model, optimal_q, policy_iteration, score, value_iteration
from .vector import VectorEnv, vector

__all__ = ["make", "vector", "model", "score", "value_iteration", "policy_iteration",
           "optimal_q", "TaxiEnv", "VectorEnv", "Model", "GameConfig", "spaces"]
__version__ = "0.1.0"
