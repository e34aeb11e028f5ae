"""Test-wide settings: headless SDL and matplotlib, never a window or a download; the shared local Ray
instance; pygame's event queue for tests that post key events."""

import os
from collections.abc import Iterator

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")


@pytest.fixture(scope="session")
def ray_local(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """ONE local Ray instance of 2 CPUs for the test session (its files under pytest's temp dir),
    shut down at the end; tests using it are marked ``@pytest.mark.xdist_group("ray")`` so that
    ``--dist loadgroup`` runs them all on one worker."""
    from hcs_gym.distributed import ray_session

    with ray_session(num_cpus=2, temp_dir=tmp_path_factory.getbasetemp()):
        yield


@pytest.fixture
def event_queue() -> Iterator[None]:
    """pygame's event queue, empty before and after the test (for posted key events)."""
    import pygame

    pygame.display.init()
    pygame.event.clear()
    yield
    if pygame.display.get_init():  # a closed human window quits the display
        pygame.event.clear()
