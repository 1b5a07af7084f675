"""Shared test helper: fly one episode with a policy."""

from uav_threat_env import MAX_EPISODE_STEPS


def fly_episode(env, policy, seed=None, max_steps=MAX_EPISODE_STEPS):
    """Reset with ``seed`` and fly ``policy`` until the episode ends, at most ``max_steps`` steps (so an
    unwrapped env without a time limit cannot hang a test). Returns (final info, total reward, terminated)."""
    obs, info = env.reset(seed=seed)
    total, terminated = 0.0, False
    for _ in range(max_steps):
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
        total += reward
        if terminated or truncated:
            break
    return info, total, terminated
