"""A2C in one file of plain PyTorch on taxirl's Python environment: the peer that
`taxi train --algo ppo --in-process` is timed against (bench/ppo_vs_peer.sh).

What a user would write instead of taxirl: Stable-Baselines3's A2C defaults with the
changes that the peers' measurements found make it learn Taxi at all (the peers'
RESULTS.md, sections 1-2):
- input: the `features` observation (SPEC 3; 19 dims classic, 22 three passengers);
- network: MLP 128-128 (ReLU), a 6-way softmax policy head and a linear value head,
  PyTorch's default initialisation;
- invalid-action masking (SPEC 5) in acting, in the loss, in the entropy and in the
  greedy policy that is scored;
- rewards divided by 20 for learning (the scores use the game's own rewards);
- 16 vectorised environments x 5 steps per update, n-step returns bootstrapped from V at
  the cut and at a truncation (from the last observation), 0 past a terminal state;
- loss: mean of -log pi(a|s) A - 0.01 H + 0.5 (R - V)^2, RMSProp (alpha 0.99,
  eps 1e-5), learning rate 7e-4, gamma 0.99, gradient-norm clip 0.5; one thread.

"Solved": taxirl's exact score of the masked greedy policy has gap < 0.01 (SPEC 4). It is
checked every CHECK_EVERY_UPDATES updates (2,000 env steps), a far finer grain than
the 2 s of RESULTS.md, so that the peer's time to solve is not rounded up; the checks'
time is excluded from the training time reported. The run stops when solved or when
the training time reaches --budget. Deterministic given --seed (torch and numpy seeds,
environment i seeded seed + i); only the times vary.

Needs Debian's python3-torch and python3-numpy and taxirl's Python module, e.g.

  LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/openblas-pthread \\
    PYTHONPATH=build/python /usr/bin/python3 bench/peers/a2c_torch.py --game classic --seed 1

(the LD_LIBRARY_PATH loads OpenBLAS for this process: Debian's default reference BLAS
makes torch several times slower). Prints one JSON line at the end.
"""
import argparse
import json
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import taxirl

NUM_ACTIONS = 6  # SPEC 1: south, north, east, west, pickup, dropoff
NUM_ENVS = 16
STEPS_PER_UPDATE = 5
HIDDEN = 128
LEARNING_RATE = 7e-4
RMSPROP_ALPHA = 0.99
RMSPROP_EPS = 1e-5
GAMMA = 0.99
ENTROPY_BETA = 0.01
VALUE_COEFFICIENT = 0.5
GRAD_CLIP = 0.5
REWARD_SCALE = 1.0 / 20.0
CHECK_EVERY_UPDATES = 25
# A masked logit: exp() of it is exactly 0, and 0 * log p stays finite in the entropy.
MASKED_LOGIT = -1e9


class ActorCritic(nn.Module):
    def __init__(self, inputs):
        super().__init__()
        self.body = nn.Sequential(nn.Linear(inputs, HIDDEN), nn.ReLU(),
                                  nn.Linear(HIDDEN, HIDDEN), nn.ReLU())
        self.policy = nn.Linear(HIDDEN, NUM_ACTIONS)
        self.value = nn.Linear(HIDDEN, 1)

    def forward(self, obs, mask):
        """Masked log-probabilities (batch x 6) and values (batch)."""
        hidden = self.body(obs)
        logits = self.policy(hidden).masked_fill(~mask, MASKED_LOGIT)
        return F.log_softmax(logits, dim=-1), self.value(hidden).squeeze(-1)

    def values(self, obs):
        return self.value(self.body(obs)).squeeze(-1)


def every_state(game):
    """The features and action masks of all states, for the greedy policy."""
    env = taxirl.make(game, obs_type="features")
    model = env.model()
    features = np.stack([env.reset(options={"state": s})[0] for s in range(model.num_states)])
    return (torch.from_numpy(features.astype(np.float32)),
            torch.from_numpy(model.action_masks.copy()))


def greedy_report(net, game, features, masks):
    with torch.no_grad():
        log_probs, _ = net(features, masks)
    return taxirl.score(log_probs.argmax(dim=1).numpy(), game=game)


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--game", choices=("classic", "three"), default="classic")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--budget", type=float, default=120.0,
                        help="seconds of training (checks excluded) before giving up")
    return parser.parse_args()


def main():
    args = parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)

    envs = taxirl.vector(args.game, NUM_ENVS, seed=args.seed, obs_type="features",
                         autoreset_mode="same_step")
    features, masks = every_state(args.game)
    net = ActorCritic(features.shape[1])
    optimizer = torch.optim.RMSprop(net.parameters(), lr=LEARNING_RATE, alpha=RMSPROP_ALPHA,
                                    eps=RMSPROP_EPS)

    obs_buffer = torch.zeros(STEPS_PER_UPDATE, NUM_ENVS, features.shape[1])
    mask_buffer = torch.zeros(STEPS_PER_UPDATE, NUM_ENVS, NUM_ACTIONS, dtype=torch.bool)
    action_buffer = torch.zeros(STEPS_PER_UPDATE, NUM_ENVS, dtype=torch.int64)
    reward_buffer = torch.zeros(STEPS_PER_UPDATE, NUM_ENVS)
    # 1 where the step ended its episode: the return does not run on into the next one.
    done_buffer = torch.zeros(STEPS_PER_UPDATE, NUM_ENVS)

    obs, info = envs.reset()
    obs = torch.from_numpy(obs.astype(np.float32))
    mask = torch.from_numpy(info["action_mask"])
    env_steps = updates = 0
    check_seconds = 0.0
    solved_at = None
    report = None
    start = time.perf_counter()
    while True:
        for t in range(STEPS_PER_UPDATE):
            with torch.no_grad():
                log_probs, _ = net(obs, mask)
            actions = torch.multinomial(log_probs.exp(), 1).squeeze(1)
            next_obs, rewards, terminated, truncated, info = envs.step(actions.numpy())
            rewards = torch.from_numpy(rewards.astype(np.float32)) * REWARD_SCALE
            if truncated.any():
                # A truncated episode is not over for the value: bootstrap from V of its last
                # observation (info["final_obs"]; `next_obs` is already the next episode's).
                rows = torch.from_numpy(np.flatnonzero(truncated))
                last = torch.from_numpy(info["final_obs"][truncated].astype(np.float32))
                with torch.no_grad():
                    rewards[rows] += GAMMA * net.values(last)
            obs_buffer[t], mask_buffer[t], action_buffer[t] = obs, mask, actions
            reward_buffer[t] = rewards
            done_buffer[t] = torch.from_numpy(terminated | truncated).float()
            obs = torch.from_numpy(next_obs.astype(np.float32))
            mask = torch.from_numpy(info["action_mask"])
        env_steps += NUM_ENVS * STEPS_PER_UPDATE

        with torch.no_grad():
            running = net.values(obs)
        returns = torch.zeros(STEPS_PER_UPDATE, NUM_ENVS)
        for t in reversed(range(STEPS_PER_UPDATE)):
            running = reward_buffer[t] + GAMMA * running * (1.0 - done_buffer[t])
            returns[t] = running

        log_probs, values = net(obs_buffer.view(-1, features.shape[1]),
                                mask_buffer.view(-1, NUM_ACTIONS))
        returns = returns.view(-1)
        advantages = (returns - values).detach()
        chosen = log_probs.gather(1, action_buffer.view(-1, 1)).squeeze(1)
        entropy = -(log_probs.exp() * log_probs).sum(dim=1)
        loss = (-(chosen * advantages).mean() - ENTROPY_BETA * entropy.mean()
                + VALUE_COEFFICIENT * F.mse_loss(values, returns))
        optimizer.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(net.parameters(), GRAD_CLIP)
        optimizer.step()
        updates += 1

        training_seconds = time.perf_counter() - start - check_seconds
        out_of_time = training_seconds >= args.budget
        if updates % CHECK_EVERY_UPDATES == 0 or out_of_time:
            check_start = time.perf_counter()
            report = greedy_report(net, args.game, features, masks)
            check_seconds += time.perf_counter() - check_start
            if report["solved"]:
                solved_at = (training_seconds, env_steps)
        if solved_at or out_of_time:
            break

    print(json.dumps({
        "program": "a2c_torch", "game": args.game, "seed": args.seed,
        "solved": solved_at is not None,
        "seconds_to_solved": round(solved_at[0], 3) if solved_at else None,
        "env_steps_to_solved": solved_at[1] if solved_at else None,
        "env_steps": env_steps, "seconds": round(training_seconds, 3),
        "updates": updates, "gap": round(report["gap"], 4),
        "check_seconds": round(check_seconds, 3),
        "blas": "openblas" if "openblas" in open("/proc/self/maps").read() else "reference"}))


if __name__ == "__main__":
    main()
