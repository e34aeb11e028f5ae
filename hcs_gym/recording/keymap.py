"""The one key map of every hcs-gym window (``drive``, ``replay --render``, ``rollout --render``).

:data:`KEY_MAP` names each :class:`Action` and its keys; :class:`KeyInput` reads pygame's event queue
through it, and :func:`key_help` writes the on-screen key help from it, so a key is changed in one
place for every window. Each window answers the actions it lists (:data:`DRIVE_ACTIONS`,
:data:`VIEWER_ACTIONS`, and the advice on/off key of ``hcs-gym teach``, which its session companion
adds), so no window can give a key another meaning.

Closing the window (its close button, the window manager) always means :attr:`Action.QUIT`.
:class:`KeyInput` keeps its own set of held keys, so posted events drive it exactly like real ones
(``pygame.key.get_pressed`` would ignore posted events). pygame is imported only when keys are read,
so a command's ``--help`` can quote the map without loading it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from enum import StrEnum


class Action(StrEnum):
    """What a key does in a window."""

    QUIT = "quit"
    START = "start"
    PAUSE = "pause"
    NEXT = "next"
    RESTART = "restart"
    ADVICE = "advice"
    LEFT = "left"
    RIGHT = "right"
    GAS = "gas"
    BRAKE = "brake"


@dataclass(frozen=True)
class Binding:
    """An action's keys (pygame key constant names), their label and help text for the screen."""

    action: Action
    keys: tuple[str, ...]
    label: str
    help: str
    held: bool = False
    """True: the action lasts while a key is held (driving); False: each press acts once."""

    @property
    def codes(self) -> tuple[int, ...]:
        """The pygame key codes of :attr:`keys`."""
        import pygame

        return tuple(getattr(pygame, name) for name in self.keys)


KEY_MAP: tuple[Binding, ...] = (
    Binding(Action.QUIT, ("K_ESCAPE",), "Esc", "end"),
    Binding(Action.START, ("K_RETURN", "K_KP_ENTER"), "Enter", "start"),
    Binding(Action.PAUSE, ("K_SPACE",), "Space", "pause"),
    Binding(Action.NEXT, ("K_n",), "N", "next episode"),
    Binding(Action.RESTART, ("K_r",), "R", "restart run (not recorded)"),
    Binding(Action.ADVICE, ("K_h",), "H", "advice on/off"),
    Binding(Action.LEFT, ("K_LEFT", "K_a"), "←/A", "steer left", held=True),
    Binding(Action.RIGHT, ("K_RIGHT", "K_d"), "→/D", "steer right", held=True),
    Binding(Action.GAS, ("K_UP", "K_w"), "↑/W", "gas", held=True),
    Binding(Action.BRAKE, ("K_DOWN", "K_s"), "↓/S", "brake", held=True),
)
BINDINGS: dict[Action, Binding] = {binding.action: binding for binding in KEY_MAP}

DRIVE_ACTIONS: tuple[Action, ...] = (
    Action.START,
    Action.PAUSE,
    Action.RESTART,
    Action.QUIT,
    Action.LEFT,
    Action.RIGHT,
    Action.GAS,
    Action.BRAKE,
)
"""What ``hcs-gym drive`` answers."""
VIEWER_ACTIONS: tuple[Action, ...] = (Action.PAUSE, Action.NEXT, Action.QUIT)
"""What the ``replay --render`` and ``rollout --render`` windows answer."""


def action_of_key(key: int, actions: Iterable[Action] = tuple(Action)) -> Action | None:
    """The action among ``actions`` that pygame key code ``key`` triggers, or None."""
    for action in actions:
        if key in BINDINGS[action].codes:
            return action
    return None


def key_help(actions: Iterable[Action], paused: bool = False) -> str:
    """One HUD line naming the press keys of ``actions`` (driving keys are left out: they are held)."""
    pressed = [BINDINGS[action] for action in actions if not BINDINGS[action].held]
    if paused:
        resume = [f"{b.label} resumes" for b in pressed if b.action is Action.PAUSE]
        others = [f"{b.label} {b.help}" for b in pressed if b.action is not Action.PAUSE]
        return " · ".join(["PAUSED", *resume, *others])
    return " · ".join(f"{b.label} {b.help}" for b in pressed)


def key_table(actions: Iterable[Action]) -> list[str]:
    """One line per action of ``actions``, driving keys included ("←/A  steer left"): the full key help."""
    bindings = [BINDINGS[action] for action in actions]
    width = max((len(b.label) for b in bindings), default=0)
    return [f"{b.label:<{width}}  {b.help}" for b in bindings]


@dataclass
class KeyInput:
    """A window's input state, updated from pygame's event queue by :meth:`poll`."""

    actions: tuple[Action, ...] = VIEWER_ACTIONS
    held: set[Action] = field(default_factory=set)
    paused: bool = False
    quit_requested: bool = False
    presses: list[Action] = field(default_factory=list)
    """One-shot presses (start, next, restart, advice) not yet taken by :meth:`take`."""
    any_key: bool = False
    """True once any key went down (mapped or not) since :meth:`take_any_key`."""

    def poll(self) -> None:
        """Consume every pending pygame event (call once per frame)."""
        import pygame

        for event in pygame.event.get():
            if event.type == pygame.QUIT:
                self.quit_requested = True
            elif event.type == pygame.WINDOWFOCUSLOST:
                self.held.clear()  # key-up events are lost while another window has the focus
            elif event.type in (pygame.KEYDOWN, pygame.KEYUP):
                self.any_key = self.any_key or event.type == pygame.KEYDOWN
                self._key(event.key, event.type == pygame.KEYDOWN)

    def _key(self, key: int, down: bool) -> None:
        action = action_of_key(key, self.actions)
        if action is None:
            return
        if BINDINGS[action].held:
            (self.held.add if down else self.held.discard)(action)
        elif not down:
            return
        elif action is Action.QUIT:
            self.quit_requested = True
        elif action is Action.PAUSE:
            self.paused = not self.paused
        else:
            self.presses.append(action)

    def take(self, action: Action) -> bool:
        """Whether ``action`` was pressed since it was last taken (and forget those presses)."""
        pressed = action in self.presses
        self.presses = [other for other in self.presses if other is not action]
        return pressed

    def take_any_key(self) -> bool:
        """Whether any key went down since this was last asked (and forget it)."""
        pressed, self.any_key = self.any_key, False
        return pressed
