"""PPO in pure JAX + optax, jitted end to end with a ``train.fast_env.BatchedEnv``: ``lax.scan`` over the rollout's
steps, the env batched over copies, GAE, shuffled minibatch epochs; observation and reward normalisation as
SB3's ``VecNormalize`` with its running statistics in the jitted state. No host transfer inside a rollout.

The semantics are Stable-Baselines3 PPO's (2.x), so that a configuration of ``train/configs/ppo.yaml`` means the
same thing here: ``MlpPolicy``'s separate ``pi``/``vf`` MLPs (orthogonal init, gains sqrt(2) / 0.01 / 1),
a state-independent ``log_std``, Gaussian actions sampled unbounded, stored unclipped and clipped to the ``Box``
only for the env (``squash_output=False``: no tanh), a categorical head for ``Discrete``; one Adam (eps 1e-5)
over the summed loss ``pg + ent_coef * -entropy + vf_coef * mse`` with global gradient clipping; advantages
normalised per minibatch (unbiased std, as torch's); the value of the final observation added to the reward of
truncated episodes; ``lin_X`` schedules evaluated once per update at SB3's progress; ``target_kl`` early stop;
minibatches of ``batch_size`` with a shorter last one when it does not divide the rollout (masked here).

Parameters are a dict of arrays named as the SB3 policy's ``state_dict`` (``train.fast_export`` maps them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
import optax

ACTIVATIONS = {"tanh": jnp.tanh, "relu": jax.nn.relu, "elu": jax.nn.elu, "leaky_relu": jax.nn.leaky_relu,
               "gelu": lambda x: jax.nn.gelu(x, approximate=False), "silu": jax.nn.silu}


@dataclass(frozen=True)
class PPOSettings:
    """SB3 PPO's keywords (``stable_baselines3.PPO``'s defaults) and ``VecNormalize``'s, as ``train.fast`` takes
    them from a config. ``learning_rate`` and ``clip_range`` are a number or ``("lin", start)``."""

    n_envs: int = 4
    n_steps: int = 2048
    batch_size: int = 64
    n_epochs: int = 10
    gamma: float = 0.99
    gae_lambda: float = 0.95
    learning_rate: Any = 3e-4
    clip_range: Any = 0.2
    clip_range_vf: Any = None
    normalize_advantage: bool = True
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    target_kl: float | None = None
    pi_arch: tuple[int, ...] = (64, 64)
    vf_arch: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    log_std_init: float = 0.0
    ortho_init: bool = True
    norm_obs: bool = False
    norm_reward: bool = False
    clip_obs: float = 10.0
    clip_reward: float = 10.0
    epsilon: float = 1e-8
    total_timesteps: int = 100_000

    @property
    def rollout_size(self) -> int:
        return self.n_envs * self.n_steps

    @property
    def n_minibatches(self) -> int:
        return math.ceil(self.rollout_size / self.batch_size)

    @property
    def n_updates(self) -> int:
        """Rollouts until ``total_timesteps`` is reached (SB3 always finishes a rollout)."""
        return math.ceil(self.total_timesteps / self.rollout_size)


def schedule_value(value, progress_remaining):
    """SB3's ``LinearSchedule(start, 0, 1)`` for ``("lin", start)``, else the constant."""
    if isinstance(value, tuple):
        return value[1] * jnp.clip(progress_remaining, 0.0, 1.0)
    return jnp.asarray(value, jnp.float32)


# ---------------------------------------------------------------- networks

def _dense(key, n_in: int, n_out: int, gain: float, ortho: bool):
    if ortho:
        w = jax.nn.initializers.orthogonal(scale=gain)(key, (n_in, n_out), jnp.float32)
    else:  # torch nn.Linear's default: U(-1/sqrt(in), 1/sqrt(in)) for weight and bias
        bound = 1.0 / math.sqrt(n_in)
        w = jax.random.uniform(key, (n_in, n_out), jnp.float32, -bound, bound)
    return w, jnp.zeros((n_out,), jnp.float32)


def init_params(key, settings: PPOSettings, obs_size: int, action_space: gym.spaces.Space) -> dict:
    """Policy parameters in SB3 ``ActorCriticPolicy``'s layout (weights stored [in, out])."""
    n_out = action_dim(action_space) if isinstance(action_space, gym.spaces.Box) else int(action_space.n)
    keys = iter(jax.random.split(key, len(settings.pi_arch) + len(settings.vf_arch) + 2))
    params = {}
    for net, arch in (("policy_net", settings.pi_arch), ("value_net", settings.vf_arch)):
        size = obs_size
        for i, width in enumerate(arch):
            w, b = _dense(next(keys), size, width, math.sqrt(2), settings.ortho_init)
            params[f"mlp_extractor.{net}.{2 * i}.weight"], params[f"mlp_extractor.{net}.{2 * i}.bias"] = w, b
            size = width
    last_pi = settings.pi_arch[-1] if settings.pi_arch else obs_size
    last_vf = settings.vf_arch[-1] if settings.vf_arch else obs_size
    params["action_net.weight"], params["action_net.bias"] = _dense(next(keys), last_pi, n_out, 0.01,
                                                                    settings.ortho_init)
    params["value_net.weight"], params["value_net.bias"] = _dense(next(keys), last_vf, 1, 1.0, settings.ortho_init)
    if isinstance(action_space, gym.spaces.Box):
        params["log_std"] = jnp.full((n_out,), settings.log_std_init, jnp.float32)
    return params


def action_dim(space: gym.spaces.Box) -> int:
    return int(np.prod(space.shape))


def _mlp(params: dict, net: str, n_layers: int, x, activation):
    for i in range(n_layers):
        x = activation(x @ params[f"mlp_extractor.{net}.{2 * i}.weight"] + params[f"mlp_extractor.{net}.{2 * i}.bias"])
    return x


def forward(params: dict, obs, settings: PPOSettings):
    """(action mean or logits, value) for normalised observations ``obs`` [..., d]."""
    act = ACTIVATIONS[settings.activation]
    latent_pi = _mlp(params, "policy_net", len(settings.pi_arch), obs, act)
    latent_vf = _mlp(params, "value_net", len(settings.vf_arch), obs, act)
    head = latent_pi @ params["action_net.weight"] + params["action_net.bias"]
    value = (latent_vf @ params["value_net.weight"] + params["value_net.bias"])[..., 0]
    return head, value


def log_prob_entropy(params: dict, head, action, discrete: bool):
    """Log-probability of ``action`` and the entropy (summed over action dimensions, as SB3's)."""
    if discrete:
        logp_all = jax.nn.log_softmax(head)
        logp = jnp.take_along_axis(logp_all, action[..., None].astype(jnp.int32), axis=-1)[..., 0]
        entropy = -jnp.sum(jnp.exp(logp_all) * logp_all, axis=-1)
        return logp, entropy
    log_std = params["log_std"]
    logp = jnp.sum(-0.5 * ((action - head) / jnp.exp(log_std)) ** 2 - log_std - 0.5 * math.log(2 * math.pi), -1)
    entropy = jnp.sum(0.5 + 0.5 * math.log(2 * math.pi) + log_std) * jnp.ones(head.shape[:-1])
    return logp, entropy


def sample_action(key, params: dict, head, discrete: bool):
    if discrete:
        return jax.random.categorical(key, head)
    return head + jnp.exp(params["log_std"]) * jax.random.normal(key, head.shape)


def deterministic_action(head, action_space: gym.spaces.Space):
    """SB3's ``predict(deterministic=True)``: the mode, clipped to the ``Box``."""
    if isinstance(action_space, gym.spaces.Discrete):
        return jnp.argmax(head, axis=-1)
    return jnp.clip(head, jnp.asarray(action_space.low), jnp.asarray(action_space.high))


# ---------------------------------------------------------------- VecNormalize

class RunningMeanStd(NamedTuple):
    """SB3's ``RunningMeanStd``: mean, var, count (starts at 1e-4)."""

    mean: jax.Array
    var: jax.Array
    count: jax.Array

    @staticmethod
    def create(shape=()) -> RunningMeanStd:
        return RunningMeanStd(jnp.zeros(shape, jnp.float32), jnp.ones(shape, jnp.float32),
                              jnp.asarray(1e-4, jnp.float32))

    def update(self, batch) -> RunningMeanStd:
        """Chan et al.'s parallel update with a batch (first axis), as ``RunningMeanStd.update``."""
        batch_mean, batch_var, batch_count = jnp.mean(batch, 0), jnp.var(batch, 0), batch.shape[0]
        delta = batch_mean - self.mean
        total = self.count + batch_count
        mean = self.mean + delta * batch_count / total
        m2 = self.var * self.count + batch_var * batch_count + delta ** 2 * self.count * batch_count / total
        return RunningMeanStd(mean, m2 / total, total)


def normalize_obs(rms: RunningMeanStd, obs, settings: PPOSettings):
    if not settings.norm_obs:
        return obs
    return jnp.clip((obs - rms.mean) / jnp.sqrt(rms.var + settings.epsilon), -settings.clip_obs, settings.clip_obs)


# ---------------------------------------------------------------- the training state

class TrainState(NamedTuple):
    params: dict
    opt_state: Any
    env_state: Any
    obs: jax.Array            # last observation, normalised with the statistics of its step (SB3's _last_obs)
    obs_rms: RunningMeanStd
    ret_rms: RunningMeanStd
    returns: jax.Array        # VecNormalize's discounted return per copy
    key: jax.Array
    timesteps: jax.Array
    ep_return: jax.Array      # raw return and length of each copy's running episode (Monitor's)
    ep_length: jax.Array


class Rollout(NamedTuple):
    obs: jax.Array
    action: jax.Array
    reward: jax.Array
    done: jax.Array
    value: jax.Array
    log_prob: jax.Array


def make_optimizer(settings: PPOSettings):
    return optax.chain(optax.clip_by_global_norm(settings.max_grad_norm),
                       optax.inject_hyperparams(optax.adam)(learning_rate=1.0, eps=1e-5))


def init_state(key, settings: PPOSettings, env, params: dict | None = None,
               obs_rms: RunningMeanStd | None = None) -> TrainState:
    """A fresh state: parameters, optimiser, ``n_envs`` copies reset, statistics updated with the reset
    observations (as ``VecNormalize.reset``). ``params`` replace the initial ones they name (``init_from``'s
    weights); ``obs_rms`` are the observation statistics to start from instead of SB3's initial ones."""
    k_params, k_env, k_run = jax.random.split(key, 3)
    fresh = init_params(k_params, settings, env.observation_size, env.action_space)
    params = {**fresh, **{name: jnp.asarray(value, fresh[name].dtype) for name, value in (params or {}).items()}}
    opt_state = make_optimizer(settings).init(params)
    env_state, raw = env.reset(env.params, k_env, settings.n_envs)
    obs_rms = RunningMeanStd.create((env.observation_size,)) if obs_rms is None else RunningMeanStd(
        *(jnp.asarray(x, jnp.float32) for x in obs_rms))
    if settings.norm_obs:
        obs_rms = obs_rms.update(raw)
    n = settings.n_envs
    return TrainState(params, opt_state, env_state, normalize_obs(obs_rms, raw, settings), obs_rms,
                      RunningMeanStd.create(()), jnp.zeros(n, jnp.float32), k_run, jnp.asarray(0, jnp.int32),
                      jnp.zeros(n, jnp.float32), jnp.zeros(n, jnp.int32))


def state_template(settings: PPOSettings, env):
    """The shapes and dtypes of ``init_state``'s ``TrainState`` (``jax.eval_shape``: nothing is computed)."""
    return jax.eval_shape(lambda key: init_state(key, settings, env), jax.random.PRNGKey(0))


def state_arrays(state: TrainState) -> dict[str, np.ndarray]:
    """Every array of ``state`` on the host, named by its pytree path (``jax.tree_util.keystr``): parameters,
    optimiser moments and count, env state of every copy, last observations, statistics, RNG key, counters."""
    leaves, _ = jax.tree_util.tree_flatten_with_path(state)
    return {jax.tree_util.keystr(path): np.asarray(jax.device_get(leaf)) for path, leaf in leaves}


def restore_state(arrays: dict, template) -> TrainState:
    """The ``TrainState`` of ``state_arrays``' ``arrays`` in the structure of ``template`` (``state_template``);
    ValueError naming an array that is missing, unexpected, or of another shape or dtype than the template's."""
    leaves, treedef = jax.tree_util.tree_flatten_with_path(template)
    names = [jax.tree_util.keystr(path) for path, _ in leaves]
    missing, unexpected = sorted(set(names) - set(arrays)), sorted(set(arrays) - set(names))
    if missing or unexpected:
        raise ValueError(f"the saved state is not this run's: missing {missing}, unexpected {unexpected}")
    restored = []
    for name, (_, leaf) in zip(names, leaves):
        value = np.asarray(arrays[name])
        if value.shape != tuple(leaf.shape) or value.dtype != leaf.dtype:
            raise ValueError(f"the saved {name} is {value.shape} {value.dtype}, this run's is {tuple(leaf.shape)} "
                             f"{leaf.dtype}")
        restored.append(jnp.asarray(value))
    return jax.tree_util.tree_unflatten(treedef, restored)


def make_rollout(settings: PPOSettings, env):
    """``rollout(state, env_params) -> (state, Rollout, last_value, episode stats)``: ``n_steps`` steps of every
    copy."""
    discrete = isinstance(env.action_space, gym.spaces.Discrete)
    low = None if discrete else jnp.asarray(env.action_space.low, jnp.float32)
    high = None if discrete else jnp.asarray(env.action_space.high, jnp.float32)

    def rollout(state: TrainState, env_params):
        def one_step(state: TrainState, _):
            key, k_act, k_env = jax.random.split(state.key, 3)
            head, value = forward(state.params, state.obs, settings)
            action = sample_action(k_act, state.params, head, discrete)
            log_prob, _ = log_prob_entropy(state.params, head, action, discrete)
            env_action = action if discrete else jnp.clip(action, low, high)
            env_state, raw, reward, terminated, truncated, final_raw, success = env.step(env_params, k_env,
                                                                                          state.env_state, env_action)
            done = terminated | truncated
            obs_rms = state.obs_rms.update(raw) if settings.norm_obs else state.obs_rms
            obs = normalize_obs(obs_rms, raw, settings)
            returns, ret_rms, scaled = state.returns, state.ret_rms, reward
            if settings.norm_reward:
                returns = returns * settings.gamma + reward
                ret_rms = ret_rms.update(returns)
                scaled = jnp.clip(reward / jnp.sqrt(ret_rms.var + settings.epsilon), -settings.clip_reward,
                                  settings.clip_reward)
                returns = jnp.where(done, 0.0, returns)
            # SB3: a truncated episode's reward gets gamma * V(terminal observation) (TimeLimit.truncated: not
            # where the last step also terminated it)
            timeout = truncated & ~terminated

            def bootstrap():
                _, final_value = forward(state.params, normalize_obs(obs_rms, final_raw, settings), settings)
                return jnp.where(timeout, settings.gamma * final_value, 0.0)
            scaled = scaled + jax.lax.cond(jnp.any(timeout), bootstrap, lambda: jnp.zeros_like(scaled))
            ep_return = state.ep_return + reward
            ep_length = state.ep_length + 1
            stats = {"done": done, "ep_return": ep_return, "ep_length": ep_length,
                     "success": success.astype(jnp.float32)}
            new = state._replace(env_state=env_state, obs=obs, obs_rms=obs_rms, ret_rms=ret_rms, returns=returns,
                                 key=key, timesteps=state.timesteps + settings.n_envs,
                                 ep_return=jnp.where(done, 0.0, ep_return), ep_length=jnp.where(done, 0, ep_length))
            return new, (Rollout(state.obs, action, scaled, done, value, log_prob), stats)

        state, (batch, stats) = jax.lax.scan(one_step, state, None, settings.n_steps)
        _, last_value = forward(state.params, state.obs, settings)
        done = stats["done"]
        count = jnp.sum(done)
        episodes = {"episodes": count,
                    "return_sum": jnp.sum(jnp.where(done, stats["ep_return"], 0.0)),
                    "length_sum": jnp.sum(jnp.where(done, stats["ep_length"], 0)),
                    "success_sum": jnp.sum(jnp.where(done, stats["success"], 0.0))}
        return state, batch, last_value, episodes

    return rollout


def gae(batch: Rollout, last_value, settings: PPOSettings):
    """(advantages, returns) as SB3's ``RolloutBuffer.compute_returns_and_advantage``."""
    def back(carry, step):
        advantage, next_value = carry
        reward, done, value = step
        non_terminal = 1.0 - done.astype(jnp.float32)
        delta = reward + settings.gamma * next_value * non_terminal - value
        advantage = delta + settings.gamma * settings.gae_lambda * non_terminal * advantage
        return (advantage, value), advantage

    _, advantages = jax.lax.scan(back, (jnp.zeros_like(last_value), last_value),
                                 (batch.reward, batch.done, batch.value), reverse=True)
    return advantages, advantages + batch.value


def make_update(settings: PPOSettings, env):
    """``update(state, batch, last_value) -> (state, metrics)``: SB3 ``PPO.train`` on one rollout."""
    discrete = isinstance(env.action_space, gym.spaces.Discrete)
    optimizer = make_optimizer(settings)
    size, mb = settings.rollout_size, settings.batch_size
    n_mb = settings.n_minibatches
    padded = n_mb * mb

    def loss_fn(params, data, mask, clip_range, clip_range_vf):
        obs, action, old_logp, old_value, advantage, returns = data
        count = jnp.sum(mask)
        mean = lambda x: jnp.sum(jnp.where(mask, x, 0.0)) / count  # noqa: E731
        head, value = forward(params, obs, settings)
        logp, entropy = log_prob_entropy(params, head, action, discrete)
        if settings.normalize_advantage:
            a_mean = mean(advantage)
            a_std = jnp.sqrt(jnp.sum(jnp.where(mask, (advantage - a_mean) ** 2, 0.0)) / jnp.maximum(count - 1, 1))
            advantage = (advantage - a_mean) / (a_std + 1e-8)
        log_ratio = logp - old_logp
        ratio = jnp.exp(log_ratio)
        pg_loss = -mean(jnp.minimum(advantage * ratio, advantage * jnp.clip(ratio, 1 - clip_range, 1 + clip_range)))
        if settings.clip_range_vf is not None:
            value = old_value + jnp.clip(value - old_value, -clip_range_vf, clip_range_vf)
        value_loss = mean((returns - value) ** 2)
        entropy_loss = -mean(entropy)
        loss = pg_loss + settings.ent_coef * entropy_loss + settings.vf_coef * value_loss
        approx_kl = mean((ratio - 1) - log_ratio)
        clip_fraction = mean((jnp.abs(ratio - 1) > clip_range).astype(jnp.float32))
        return loss, {"loss": loss, "policy_gradient_loss": pg_loss, "value_loss": value_loss,
                      "entropy_loss": entropy_loss, "approx_kl": approx_kl, "clip_fraction": clip_fraction}

    grad_fn = jax.grad(loss_fn, has_aux=True)

    def update(state: TrainState, batch: Rollout, last_value):
        advantages, returns = gae(batch, last_value, settings)
        flat = lambda x: x.reshape((size,) + x.shape[2:])  # noqa: E731
        data = tuple(map(flat, (batch.obs, batch.action, batch.log_prob, batch.value, advantages, returns)))
        progress = 1.0 - state.timesteps.astype(jnp.float32) / settings.total_timesteps
        lr = schedule_value(settings.learning_rate, progress)
        clip_range = schedule_value(settings.clip_range, progress)
        clip_range_vf = None if settings.clip_range_vf is None else schedule_value(settings.clip_range_vf, progress)
        clip_state, adam_state = state.opt_state
        opt_state = (clip_state, adam_state._replace(hyperparams={**adam_state.hyperparams, "learning_rate": lr}))

        def minibatch(carry, idx):
            params, opt_state, go = carry
            valid = idx < size
            take = jnp.where(valid, idx, 0)
            part = tuple(x[take] for x in data)
            grads, metrics = grad_fn(params, part, valid, clip_range, clip_range_vf)
            if settings.target_kl is not None:
                go = go & (metrics["approx_kl"] <= 1.5 * settings.target_kl)
            updates, new_opt = optimizer.update(grads, opt_state, params)
            new_params = optax.apply_updates(params, updates)
            params = jax.tree_util.tree_map(lambda a, b: jnp.where(go, a, b), new_params, params)
            opt_state = jax.tree_util.tree_map(lambda a, b: jnp.where(go, a, b), new_opt, opt_state)
            return (params, opt_state, go), (metrics, go)

        def epoch(carry, key):
            order = jax.random.permutation(key, size)
            order = jnp.concatenate([order, jnp.full((padded - size,), size, order.dtype)]).reshape(n_mb, mb)
            return jax.lax.scan(minibatch, carry, order)

        key, k_epochs = jax.random.split(state.key)
        (params, opt_state, _), (metrics, applied) = jax.lax.scan(
            epoch, (state.params, opt_state, jnp.asarray(True)), jax.random.split(k_epochs, settings.n_epochs))
        # SB3 logs the mean over the minibatches it trained on (and the kl of the one that stopped it)
        weight = applied.astype(jnp.float32)
        n_applied = jnp.maximum(jnp.sum(weight), 1.0)
        out = {k: jnp.sum(v * weight) / n_applied for k, v in metrics.items()}
        var_y = jnp.var(returns)
        out["explained_variance"] = jnp.where(var_y == 0, jnp.nan, 1 - jnp.var(returns - batch.value) / var_y)
        out["learning_rate"] = lr
        out["clip_range"] = clip_range
        out["n_minibatch_updates"] = jnp.sum(weight)
        if "log_std" in params:
            out["std"] = jnp.mean(jnp.exp(params["log_std"]))
        return state._replace(params=params, opt_state=opt_state, key=key), out

    return update


def make_policy(settings: PPOSettings, action_space: gym.spaces.Space):
    """``act(params, obs_rms, raw_obs) -> action``: the deterministic action for raw observations."""
    def act(params, obs_rms, raw):
        head, _ = forward(params, normalize_obs(obs_rms, raw, settings), settings)
        return deterministic_action(head, action_space)
    return act


def make_evaluate(settings: PPOSettings, env, n_episodes: int):
    """``evaluate(params, obs_rms, eval_params) -> (returns, lengths, successes)`` of the deterministic policy on
    the env's ``n_episodes`` fixed evaluation episodes (one copy each, to its first episode end), as SB3's
    ``evaluate_policy`` on ``EvalCallback``'s env: observations normalised with the training statistics, frozen;
    raw rewards."""
    act = make_policy(settings, env.action_space)
    steps = env.max_episode_steps

    def evaluate(params, obs_rms, eval_params):
        env_state, obs = env.reset_eval(eval_params, n_episodes)

        def one_step(carry, key):
            env_state, obs, running, total, length, success = carry
            action = act(params, obs_rms, obs)
            env_state, obs, reward, terminated, truncated, _, ok = env.step_eval(eval_params, key, env_state, action)
            total = total + jnp.where(running, reward, 0.0)
            length = length + running.astype(jnp.int32)
            success = jnp.where(running & (terminated | truncated), ok, success)
            running = running & ~(terminated | truncated)
            return (env_state, obs, running, total, length, success), None

        zeros = jnp.zeros(n_episodes, jnp.float32)
        init = (env_state, obs, jnp.ones(n_episodes, bool), zeros, jnp.zeros(n_episodes, jnp.int32),
                jnp.zeros(n_episodes, bool))
        keys = jax.random.split(jax.random.PRNGKey(0), steps)
        (_, _, _, total, length, success), _ = jax.lax.scan(one_step, init, keys)
        return total, length, success

    return evaluate
