"""The Python client (client/python) against real servers: stubs generated from proto/ with
protoc and grpc_python_plugin, the batch Generate example, and the stream example steering a
session (pause, reseed, noise) over a round_robin channel to two replicas while the one serving
it gets SIGTERM: the example reconnects with its last pose and the BVH file continues; then the
group example's four characters on one StreamGroup call, one of them stopped half way."""
import os
import re
import signal
import subprocess
import sys

from harness import (DATA_DIR, SOURCE_DIR, Harness, dropped_frames, eventually, frames_of,
                     reconnected_after, sample, session_on)
from motion_steps import check_switch, read_bvh, real_largest_steps

PYTHON = os.path.join(SOURCE_DIR, "client", "python")
FRAMES = 150


def example(h, name, *args, log):
    env = dict(os.environ, MOTION_PYTHON_STUBS=h.path("stubs"))
    return h.start([sys.executable, os.path.join(PYTHON, name), *args], log, env)


def main():
    real = real_largest_steps(DATA_DIR, 30)
    with Harness("python-client") as h:
        subprocess.run(["bash", os.path.join(PYTHON, "generate_stubs.sh"), h.path("stubs")],
                       check=True, timeout=60)
        a = h.start_server("127.0.0.2", "replica-a")
        b = h.start_server("127.0.0.3", "replica-b")
        target = f"ipv4:{a.address},{b.address}"

        gen = example(h, "generate_example.py", "--server", a.address, "--count", "3",
                      "--frames", "20", "--rng-seed", "4", "--out-dir", h.path("clips"),
                      log="generate.log")
        assert gen.wait(timeout=120) == 0, h.log(gen)
        for i in range(3):
            assert len(read_bvh(h.path("clips", f"sequence_{i:03d}.bvh"))[2]) == 20
        assert sample(h.metrics(a), "motion_generate_sequences_total") == 3
        gen = example(h, "generate_example.py", "--server", a.address, "--count", "1",
                      "--frames", "20", "--glb", "--in-place", "--out-dir", h.path("glb"),
                      log="generate_glb.log")
        assert gen.wait(timeout=120) == 0, h.log(gen)
        with open(h.path("glb", "sequence_000.glb"), "rb") as f:
            assert f.read(4) == b"glTF"
        with open(h.path("glb", "sequence_000.root_motion.csv")) as f:
            assert len(f.read().splitlines()) == 21  # the header and one line per frame

        before = frames_of(h, [a, b])
        client = example(h, "stream_example.py", "--server", target, "--lb-policy", "round_robin",
                         "--frames", str(FRAMES), "--fps", "30", "--rng-seed", "5",
                         "--reconnect", "5", "--out", h.path("walk.bvh"), log="stream.log")
        victim = eventually(lambda: session_on(h, [a, b], before, 30), 60,
                            "the stream to run on a replica")
        survivor = b if victim is a else a
        os.kill(victim.pid, signal.SIGTERM)
        assert victim.wait(timeout=60) == 0, h.log(victim)
        assert client.wait(timeout=120) == 0, h.log(client)
        log = h.log(client)
        for step in ("pause", "reseed", "noise"):
            assert f"{step} after" in log, log
        names, _, rows = read_bvh(h.path("walk.bvh"))
        assert len(rows) + dropped_frames(log) == FRAMES, (len(rows), log)
        check_switch(names, rows, reconnected_after(log), real)
        assert sample(h.metrics(survivor), "motion_sessions_started_total") == 1

        crowd = example(h, "group_example.py", "--server", survivor.address, "--characters", "4",
                        "--frames", "40", "--fps", "30", "--out-dir", h.path("crowd"), log="group.log")
        assert crowd.wait(timeout=120) == 0, h.log(crowd)
        log = h.log(crowd)
        for k in range(4):
            got = len(read_bvh(h.path("crowd", f"character_{k:03d}.bvh"))[2])
            lost = int(re.search(rf"character_{k:03d}\.bvh: \d+ frames, (\d+) dropped", log).group(1))
            if k == 0:  # stopped after 20 frames; a few more may be on their way
                assert 20 <= got + lost < 40, (got, log)
            else:
                assert got + lost == 40, (k, got, log)
        assert "frames per message: " in log, log
        assert sample(h.metrics(survivor), "motion_sessions_started_total") == 5
        print(f"python stream example: {len(rows)} frames across the switch, steered; generate: 3 clips; "
              "group: 4 characters on one stream")


if __name__ == "__main__":
    main()
