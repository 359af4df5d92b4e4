"""Shared by the operations tests: a per-test temp dir, real motion-server processes on ports
they report themselves, waiting on events with generous hang-guard deadlines, and cleanup of
everything started (also when a test fails)."""
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

BINARY_DIR = os.environ["MOTION_BINARY_DIR"]
DATA_DIR = os.environ["MOTION_DATA_DIR"]
SOURCE_DIR = os.environ["MOTION_SOURCE_DIR"]
MOTIONCTL = os.path.join(BINARY_DIR, "client", "motionctl")
SERVER = os.path.join(BINARY_DIR, "server", "motion-server")


def eventually(predicate, seconds, what):
    """Polls `predicate` until it returns something truthy; fails after `seconds` (a hang guard)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out after {seconds} s waiting for {what}")


def free_port(host="127.0.0.1"):
    """For tools that cannot report the port they bound (prometheus)."""
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def http_get(url, timeout=10):
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return r.read().decode()


class Harness:
    def __init__(self, name):
        self.dir = tempfile.mkdtemp(prefix=f"motion-{name}-")
        self.procs = []

    def path(self, *parts):
        return os.path.join(self.dir, *parts)

    def start(self, args, log, env=None, stdout=None):
        """Starts `args` with stderr (and stdout unless `stdout` names another file) in `log`."""
        err = open(self.path(log), "wb")
        out = open(self.path(stdout), "wb") if stdout else err
        proc = subprocess.Popen(args, stdout=out, stderr=err, env=env, start_new_session=True)
        proc.log = self.path(log)
        self.procs.append(proc)
        return proc

    def log(self, proc):
        with open(proc.log, errors="replace") as f:
            return f.read()

    def start_server(self, host="127.0.0.1", name="server", extra=(), models_root=None):
        """A real motion-server with the shipped models (or `models_root`'s), gRPC and metrics on
        ports it picks; returns (process, grpc address, metrics port) once health is SERVING."""
        env = dict(os.environ, OMP_NUM_THREADS="1")
        proc = self.start([SERVER, "--listen", f"{host}:0", "--metrics", f"{host}:0",
                           "--models-root", models_root or os.path.join(SOURCE_DIR, "models"),
                           "--inference-threads", "1", "--shutdown-deadline", "2", *extra],
                          f"{name}.log", env)

        def alive():
            if proc.poll() is not None:
                raise AssertionError(f"{name} exited {proc.returncode}:\n{self.log(proc)}")
            return True

        def ports():
            alive()
            text = self.log(proc)
            g = re.search(r"listening on \S+ \(port (\d+)\)", text)
            m = re.search(r"metrics on \S+ \(port (\d+)\)", text)
            return g and m and (int(g.group(1)), int(m.group(1)))

        grpc_port, metrics_port = eventually(ports, 120, f"{name} to report its ports")
        address = f"{host}:{grpc_port}"
        eventually(lambda: alive() and self.ctl(address, "--timeout", "2", "health").returncode == 0,
                   120, f"{name} health SERVING")
        proc.address, proc.metrics_port = address, metrics_port
        return proc

    def ctl(self, server, *args, timeout=120):
        """motionctl --server SERVER args...; returns the CompletedProcess (text output)."""
        return subprocess.run([MOTIONCTL, "--server", server, *args], capture_output=True,
                              text=True, timeout=timeout)

    def metrics(self, proc):
        return http_get(f"http://{proc.address.split(':')[0]}:{proc.metrics_port}/metrics")

    def close(self):
        for proc in reversed(self.procs):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
        shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if exc[0] is not None:
            for proc in self.procs:
                sys.stderr.write(f"--- {proc.log}\n{self.log(proc)[-4000:]}\n")
        self.close()


def frames_of(h, replicas):
    """motion_frames_generated_total of each replica, by pid."""
    return {r.pid: sample(h.metrics(r), "motion_frames_generated_total") for r in replicas}


def session_on(h, replicas, before, frames):
    """The replica whose live session has sent at least `frames` frames since `before`
    (frames_of the replicas when the client started), or None."""
    for r in replicas:
        text = h.metrics(r)
        if sample(text, "motion_sessions_active") == 1 and \
                sample(text, "motion_frames_generated_total") - before[r.pid] >= frames:
            return r
    return None


def reconnected_after(client_log):
    """How many frames a client (motionctl stream or the Python example) had received when its
    stream failed and it reconnected."""
    m = re.search(r"UNAVAILABLE.* after (\d+) frames; reconnecting", client_log)
    assert m, client_log
    return int(m.group(1))


def dropped_frames(client_log):
    """Paced frames the server dropped, as the client reports them (a reader that fell behind,
    possible on a loaded machine)."""
    m = re.search(r"(\d+) frames dropped", client_log)
    return int(m.group(1)) if m else 0


def sample(text, series):
    """The value of the sample line `series` (name plus labels, exactly) in Prometheus text."""
    for line in text.splitlines():
        if line.startswith(series + " "):
            return float(line.split()[-1])
    raise AssertionError(f"no series {series} in /metrics")
