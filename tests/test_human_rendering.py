"""gymnasium's HumanRendering wrapper around the env's rgb_array frames (pygame, the ``human`` extra)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import HumanRendering

import uav_threat_env  # noqa: F401
from uav_threat_env import ENV_ID


@pytest.fixture
def headless_pygame(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # a real pygame display, without a screen
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    yield
    import pygame

    pygame.quit()


def test_human_rendering_shows_the_env_frame(headless_pygame):
    import pygame

    env = HumanRendering(gym.make(ENV_ID, render_mode="rgb_array", num_dynamic_threats=1))
    env.reset(seed=1)
    for _ in range(3):
        env.step(np.zeros(2, dtype=np.float32))
    assert env.render() is None  # human mode draws to the window and returns nothing
    frame = env.env.render()  # the wrapped env's rgb_array frame of the same state
    shown = np.transpose(pygame.surfarray.array3d(pygame.display.get_surface()), (1, 0, 2))
    assert shown.shape == frame.shape == (600, 600, 3)
    np.testing.assert_array_equal(shown, frame)
    env.close()


def test_pygame_is_installed_by_the_human_extra():
    # make test installs [human]; HumanRendering raises DependencyNotInstalled without pygame
    import importlib.metadata

    requires = importlib.metadata.requires("uav-threat-env") or []
    assert any(r.startswith("pygame") and 'extra == "human"' in r for r in requires), requires
