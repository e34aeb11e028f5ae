"""A person's drive on a real X server that dies mid-run: the run in progress is saved before Xlib ends
the process (:func:`hcs_gym.render.x11.x_connection_guard`).

Starts Xvfb (Debian's ``xvfb``; refuses with a message without it), drives ``hcs-gym drive``'s session
in a child process on that display - Enter pressed by posted key events, no steering - and SIGKILLs the
X server at step ``--kill-at``. Prints the child's exit status, its last line and the episodes the
dataset holds. Expected: exit status 2, one ``session_ended`` episode of ``--kill-at`` steps (or a step
or two more: Xlib notices at its next call). Without Xvfb it says it is skipped.

    .venv/bin/python experiments/x_connection_loss.py [--kill-at 100] [--out runs/x_connection_loss]
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from hcs_gym.reporting import markdown_table

CHILD = """
import os, signal, sys
import pygame
from hcs_gym.recording.session import Phase, drive_session

out, server, kill_at = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])

def person(frame):
    if frame.phase is Phase.WAITING:
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_RETURN))
    elif frame.phase is Phase.DRIVING and frame.step == kill_at:
        os.kill(server, signal.SIGKILL)

drive_session("pat", out, road_length_m=2000.0, countdown_s=0.0, render_mode="human", on_frame=person)
print("the session returned: the X server outlived the run")
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kill-at", type=int, default=100, help="step of the run the X server dies at")
    parser.add_argument("--out", type=Path, default=Path("runs/x_connection_loss"))
    args = parser.parse_args()
    if shutil.which("Xvfb") is None:
        print("skipped: this experiment needs Xvfb (Debian: apt-get install xvfb)")
        return 0
    dataset = args.out / "pat-v0"
    shutil.rmtree(dataset, ignore_errors=True)
    args.out.mkdir(parents=True, exist_ok=True)
    display = ":87"
    server = subprocess.Popen(["Xvfb", display, "-screen", "0", "1280x800x24"], stderr=subprocess.DEVNULL)
    time.sleep(2.0)
    env = {k: v for k, v in os.environ.items() if k != "SDL_VIDEODRIVER"}
    env.update(DISPLAY=display, SDL_AUDIODRIVER="dummy")
    child = subprocess.run(
        [sys.executable, "-c", CHILD, str(dataset), str(server.pid), str(args.kill_at)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    if server.poll() is None:
        server.send_signal(signal.SIGKILL)
    server.wait()
    from hcs_gym.recording import load

    episodes = load(dataset)
    last_line = (child.stderr.strip().splitlines() or [""])[-1]
    rows = [[str(child.returncode), last_line, str(len(episodes))]]
    rows += [["", f"episode {e.index}: {e.n_steps} steps, {e.metadata.end_reason}", ""] for e in episodes]
    print(markdown_table(rows, ["exit status", "last line / episode", "episodes saved"]))
    # the IO error surfaces at the first X call after the kill: the run may hold a step or two more
    kept = len(episodes) == 1 and 0 <= episodes[0].n_steps - args.kill_at <= 5 and child.returncode == 2
    print("the run in progress was saved" if kept else "the run in progress was NOT saved")
    return 0 if kept else 1


if __name__ == "__main__":
    raise SystemExit(main())
