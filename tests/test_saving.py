"""result.save(path) and irl_course.deep.load_policy(path): every trainer's policy survives the round trip."""

import json
from fractions import Fraction

import numpy as np
import pytest
import torch

from irl_course.deep import load_policy
from irl_course.deep.ddpg import ddpg
from irl_course.deep.dqn import dqn
from irl_course.deep.ppo import ppo
from irl_course.deep.sac import sac
from irl_course.deep.td3 import td3
from irl_course.deep.trpo import trpo
from irl_course.deep.vpg import vpg

CARTPOLE = np.random.default_rng(0).normal(size=(32, 4)).astype(np.float32)
PENDULUM = np.random.default_rng(1).normal(size=(32, 3)).astype(np.float32)
TINY_AC = dict(total_steps=300, learning_starts=50, batch_size=32, buffer_size=500, eval_every=150, eval_episodes=1,
               progress=False, device="cpu")
TINY_PG = dict(n_envs=2, n_steps=64, eval_every=128, eval_episodes=1, progress=False, device="cpu")

# trainer -> (a tiny run with evaluations, the observations to compare actions on)
RUNS = {
    "dqn": lambda: (dqn("CartPole-v1", total_steps=400, learning_starts=100, train_freq=4, gradient_steps=1,
                        batch_size=32, hidden=(16,), eval_every=200, eval_episodes=1, progress=False, device="cpu"),
                    CARTPOLE),
    "dqn-dueling-noisy": lambda: (dqn("CartPole-v1", total_steps=400, learning_starts=100, train_freq=4,
                                      gradient_steps=1, batch_size=32, hidden=(16, 16), dueling=True, noisy=True,
                                      eval_every=200, eval_episodes=1, progress=False, device="cpu"), CARTPOLE),
    "vpg": lambda: (vpg("CartPole-v1", total_steps=256, hidden=(16,), **TINY_PG), CARTPOLE),
    "trpo": lambda: (trpo("Pendulum-v1", total_steps=256, hidden=(16,), **TINY_PG), PENDULUM),
    "ppo": lambda: (ppo("Pendulum-v1", total_steps=256, hidden=(16,), normalize_obs=True, **TINY_PG), PENDULUM),
    "ddpg": lambda: (ddpg("Pendulum-v1", actor_hidden=(16,), critic_hidden=(16,), **TINY_AC), PENDULUM),
    "td3": lambda: (td3("Pendulum-v1", hidden=(16,), **TINY_AC), PENDULUM),
    "sac": lambda: (sac("Pendulum-v1", hidden=(16, 16), **TINY_AC), PENDULUM),
    "sac-v1": lambda: (sac("Pendulum-v1", variant="v1", hidden=(16,), **TINY_AC), PENDULUM),
}


@pytest.fixture(scope="module", params=sorted(RUNS))
def trained(request):
    result, obs = RUNS[request.param]()
    return request.param, result, obs


def test_the_loaded_policy_acts_as_the_saved_one(trained, tmp_path):
    name, result, obs = trained
    path = result.save(tmp_path / f"{name}.pt")
    loaded = load_policy(path)
    np.testing.assert_array_equal(loaded(obs), result.policy(obs))            # a batch
    for o in obs[:3]:                                                          # and one observation at a time
        np.testing.assert_array_equal(np.asarray(loaded(o)), np.asarray(result.policy(o)))


def test_best_policy_round_trip(trained, tmp_path):
    name, result, obs = trained
    assert result.best_policy is not None                                      # evaluation was on
    loaded = load_policy(result.save(tmp_path / "best.pt", best=True))
    np.testing.assert_array_equal(loaded(obs), result.best_policy(obs))


def test_the_file_is_tensors_and_json(trained, tmp_path):
    name, result, _ = trained
    path = result.save(tmp_path / "policy.pt")
    data = torch.load(path, weights_only=True)                                 # no pickled objects inside
    assert set(data) == {"format", "version", "config", "state_dict"}
    assert all(isinstance(v, torch.Tensor) for v in data["state_dict"].values())
    config = json.loads(data["config"])
    assert config["network"] in {"QNetwork", "DeterministicActor", "SquashedGaussianActor", "CategoricalPolicy",
                                 "GaussianPolicy"}
    assert config["trainer"]


def test_the_normaliser_travels_with_the_policy(tmp_path):
    result, obs = RUNS["ppo"]()
    assert result.obs_normalizer is not None
    loaded = load_policy(result.save(tmp_path / "ppo.pt"))
    np.testing.assert_array_equal(loaded.obs_normalizer.stats.mean, result.obs_normalizer.stats.mean)
    far = obs * 50                                                             # normalisation and clipping matter here
    np.testing.assert_array_equal(loaded(far), result.policy(far))


def test_stochastic_policy_keeps_its_flag(tmp_path):
    from irl_course.deep.saving import save_policy

    result, obs = RUNS["sac"]()
    loaded = load_policy(save_policy(result.stochastic_policy, tmp_path / "stochastic.pt"))
    assert loaded.deterministic is False
    torch.manual_seed(0)
    a = loaded(obs)
    torch.manual_seed(0)
    np.testing.assert_array_equal(a, result.stochastic_policy(obs))


def test_save_best_without_evaluations_says_why(tmp_path):
    result = vpg("CartPole-v1", total_steps=128, n_envs=2, n_steps=64, hidden=(8,), progress=False, device="cpu")
    assert result.best_policy is None
    with pytest.raises(ValueError, match="no best_policy.*eval_every"):
        result.save(tmp_path / "best.pt", best=True)


# -- bad files: one clear line each --------------------------------------------------------------

@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    result, _ = RUNS["ddpg"]()
    return result.save(tmp_path_factory.mktemp("saved") / "ddpg.pt")


def _one_line_error(path, match, error=ValueError):
    with pytest.raises(error, match=match) as info:
        load_policy(path)
    assert "\n" not in str(info.value)


def test_missing_file(tmp_path):
    _one_line_error(tmp_path / "nothing.pt", "no saved policy", FileNotFoundError)


def test_not_a_torch_file(tmp_path):
    path = tmp_path / "notes.pt"
    path.write_text("hello")
    _one_line_error(path, "not a policy saved by result.save")


def test_a_pickled_object_is_refused(tmp_path):
    path = tmp_path / "pickled.pt"
    torch.save({"format": "irl_course.policy", "obj": Fraction(1, 3)}, path)    # any object torch would unpickle
    _one_line_error(path, "weights_only=True")


def test_another_torch_file(tmp_path):
    path = tmp_path / "weights.pt"
    torch.save({"weight": torch.zeros(3)}, path)
    _one_line_error(path, "no 'irl_course.policy' format tag")


def test_wrong_shapes(saved, tmp_path):
    data = torch.load(saved, weights_only=True)
    key = next(k for k in data["state_dict"] if k.endswith("weight"))
    data["state_dict"][key] = torch.zeros(3, 3)
    path = tmp_path / "reshaped.pt"
    torch.save(data, path)
    _one_line_error(path, f"{key} has shape \\(3, 3\\)")


def test_missing_tensor(saved, tmp_path):
    data = torch.load(saved, weights_only=True)
    data["state_dict"].pop(next(iter(data["state_dict"])))
    path = tmp_path / "short.pt"
    torch.save(data, path)
    _one_line_error(path, "do not fit a DeterministicActor")


def test_damaged_config(saved, tmp_path):
    data = torch.load(saved, weights_only=True)
    data["config"] = "{not json"
    path = tmp_path / "damaged.pt"
    torch.save(data, path)
    _one_line_error(path, "config is damaged")


def test_only_the_courses_policies_are_saved(tmp_path):
    from irl_course.deep.saving import save_policy

    with pytest.raises(TypeError, match="policies the course's trainers return"):
        save_policy(lambda obs: 0, tmp_path / "lambda.pt")


def test_gails_policy_saves_as_the_policy_gradient_ones(tmp_path):
    from irl_course.deep.saving import save_policy
    from irl_course.irl.bc import first_episodes
    from irl_course.irl.experts import load_expert
    from irl_course.irl.gail import gail

    result = gail("CartPole-v1", first_episodes(load_expert("cartpole"), 1), total_steps=256, n_envs=2, n_steps=64,
                  progress=False)
    loaded = load_policy(save_policy(result.policy, tmp_path / "gail.pt", trainer="GAIL"))
    np.testing.assert_array_equal(loaded(CARTPOLE), result.policy(CARTPOLE))
