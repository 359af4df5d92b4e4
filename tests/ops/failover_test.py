"""Failover: two motion-server replicas on loopback (127.0.0.2, 127.0.0.3) behind one
round_robin channel. A paced stream runs on one; that replica gets SIGTERM (then, for the BVH
file, a replica gets kill -9); motionctl reconnects to the other with its last pose as the seed
and the motion continues: no gap in the frame indices it writes, and the frame across the switch
moves no more than real motion's largest frame-to-frame step. Without --reconnect, a client whose
server dies keeps what it received: a valid BVH of those frames, exit 3."""
import os
import re
import signal

from harness import (DATA_DIR, MOTIONCTL, Harness, dropped_frames, eventually, frames_of,
                     reconnected_after, sample, session_on)
from motion_steps import check_switch, read_bvh, real_largest_steps

FRAMES = 150  # 5 s at 30 fps
SWITCH_AFTER = 30  # frames a replica has sent before it is stopped


def stream(h, replicas, log, *args):
    target = "ipv4:" + ",".join(r.address for r in replicas)
    return h.start([MOTIONCTL, "--server", target, "--lb-policy", "round_robin", "stream",
                    "--fps", "30", "--frames", str(FRAMES), "--rng-seed", "5", *args],
                   log + ".log", stdout=log + ".out")


def main():
    real = real_largest_steps(DATA_DIR, 30)
    with Harness("failover") as h:
        a = h.start_server("127.0.0.2", "replica-a")
        b = h.start_server("127.0.0.3", "replica-b")

        # SIGTERM: the replica drains (END_REASON_SHUTDOWN, UNAVAILABLE); the client moves over.
        before = frames_of(h, [a, b])
        client = stream(h, [a, b], "sigterm", "--reconnect", "5")
        victim = eventually(lambda: session_on(h, [a, b], before, SWITCH_AFTER), 60,
                            "the stream to run on a replica")
        survivor = b if victim is a else a
        os.kill(victim.pid, signal.SIGTERM)
        assert victim.wait(timeout=60) == 0, h.log(victim)
        assert client.wait(timeout=120) == 0, h.log(client)
        with open(h.path("sigterm.out")) as f:
            lines = f.read().splitlines()
        names = lines[0].split()[3:]
        rows = [[float(v) for v in line.split()] for line in lines[1:]]
        indices = [int(r[0]) for r in rows]
        at = reconnected_after(h.log(client))
        assert SWITCH_AFTER <= at < len(rows), at
        # A gap across the switch could only be a frame the survivor dropped (its reader behind).
        gap = indices[at] - indices[at - 1] - 1
        assert gap <= sample(h.metrics(survivor), "motion_frames_dropped_total"), \
            f"gap across the switch: {indices[at - 2:at + 2]}"
        assert indices[0] == 0 and indices[-1] == FRAMES - 1, indices
        assert all(b > a for a, b in zip(indices, indices[1:])), "indices repeat or go back"
        assert FRAMES - len(indices) == dropped_frames(h.log(client)), "motionctl reports drops that are not the gaps in its indices"
        check_switch(names, [r[2:] for r in rows], at, real)
        assert sample(h.metrics(survivor), "motion_sessions_started_total") == 1

        # kill -9 with --out: the BVH file continues across the switch on a fresh replica.
        c = h.start_server(victim.address.split(":")[0], "replica-c")
        before = frames_of(h, [survivor, c])
        client = stream(h, [survivor, c], "kill9", "--reconnect", "5", "--out", h.path("kill9.bvh"))
        victim = eventually(lambda: session_on(h, [survivor, c], before, SWITCH_AFTER), 60,
                            "the stream to run on a replica")
        alive = c if victim is survivor else survivor
        os.kill(victim.pid, signal.SIGKILL)
        victim.wait(timeout=60)
        assert client.wait(timeout=120) == 0, h.log(client)
        names, _, rows = read_bvh(h.path("kill9.bvh"))
        assert len(rows) + dropped_frames(h.log(client)) == FRAMES, len(rows)
        check_switch(names, rows, reconnected_after(h.log(client)), real)

        # No reconnection: the frames received are written, the exit code says what happened.
        before = frames_of(h, [alive])
        client = stream(h, [alive], "single", "--out", h.path("single.bvh"))
        eventually(lambda: session_on(h, [alive], before, SWITCH_AFTER), 60, "the stream to run")
        os.kill(alive.pid, signal.SIGKILL)
        alive.wait(timeout=60)
        assert client.wait(timeout=120) == 3, h.log(client)
        assert "UNAVAILABLE" in h.log(client), h.log(client)
        m = re.search(r"wrote the (\d+) frames received \(of 150\)", h.log(client))
        assert m, h.log(client)
        _, _, rows = read_bvh(h.path("single.bvh"))
        assert len(rows) == int(m.group(1)) >= SWITCH_AFTER, (len(rows), m.group(1))
        print(f"server killed: motionctl kept {len(rows)} frames in a valid BVH and exited 3")


if __name__ == "__main__":
    main()
