"""Today's clients against the new server: the Python examples with stubs generated from motion.v1
as it was before the control API (tests/ops/api_before_control, the protos of commit 0211265),
against a server whose active model is steerable, so every header carries fields the old stubs do
not know (control_range, control). The additive changes must keep them working unchanged: the
batch Generate, a steered Stream (pause, reseed, noise) and a StreamGroup crowd."""
import os
import subprocess
import sys

from harness import BINARY_DIR, DATA_DIR, SOURCE_DIR, Harness, sample
from motion_steps import read_bvh

PYTHON = os.path.join(SOURCE_DIR, "client", "python")
OLD_API = os.path.join(SOURCE_DIR, "tests", "ops", "api_before_control")


def main():
    with Harness("old-client") as h:
        subprocess.run(["bash", os.path.join(PYTHON, "generate_stubs.sh"), h.path("old-stubs"), OLD_API],
                       check=True, timeout=60)
        root = h.path("models")
        os.makedirs(root)
        os.symlink(os.path.join(SOURCE_DIR, "models", "default"), os.path.join(root, "default"))
        train = subprocess.run([os.path.join(BINARY_DIR, "model", "tools", "motion-train"), "--out",
                                os.path.join(root, "steer"), "--data", os.path.join(DATA_DIR, "cmu"),
                                "--control", "true", "--latent", "8", "--steps", "2", "--batch", "4",
                                "--threads", "1", "--val-every", "0", "--checkpoint-every", "0"],
                               capture_output=True, text=True, timeout=300)
        assert train.returncode == 0, train.stdout + train.stderr
        server = h.start_server(models_root=root, extra=("--default-model", "steer"))
        got = h.ctl(server.address, "models", "get")
        assert got.returncode == 0 and "steerable:" in got.stdout, got.stdout + got.stderr

        env = dict(os.environ, MOTION_PYTHON_STUBS=h.path("old-stubs"))

        def example(name, *args):
            proc = h.start([sys.executable, os.path.join(PYTHON, name), "--server", server.address, *args],
                           name.replace(".py", ".log"), env)
            assert proc.wait(timeout=120) == 0, h.log(proc)
            return h.log(proc)

        example("generate_example.py", "--count", "2", "--frames", "20", "--out-dir", h.path("clips"))
        for i in range(2):
            assert len(read_bvh(h.path("clips", f"sequence_{i:03d}.bvh"))[2]) == 20
        log = example("stream_example.py", "--frames", "60", "--fps", "30", "--rng-seed", "3",
                      "--out", h.path("walk.bvh"))
        for step in ("pause", "reseed", "noise"):
            assert f"{step} after" in log, log
        assert len(read_bvh(h.path("walk.bvh"))[2]) > 0
        example("group_example.py", "--characters", "3", "--frames", "30", "--out-dir", h.path("crowd"))
        for k in range(3):
            assert len(read_bvh(h.path("crowd", f"character_{k:03d}.bvh"))[2]) > 0
        assert sample(h.metrics(server), "motion_sessions_started_total") == 4
        print("old-API stubs against a steerable model: generate, a steered stream and a 3-character group work")


if __name__ == "__main__":
    main()
