#!/usr/bin/env python3
"""Opens a motion stream, steers it (pause, reseed, noise) and writes the motion as a BVH file.

    client/python/generate_stubs.sh
    python3 client/python/stream_example.py --server localhost:50051 --frames 240 --fps 30 --out walk.bvh

Steering, by frames received: at 1/4 pause (resumed 0.5 s later), at 1/2 reseed from a random
frame of the model's seed trials (indices continue), at 3/4 halve the noise. With --reconnect N,
a stream that fails with UNAVAILABLE (its replica shuts down or dies) is reopened, up to N times,
on whichever replica the channel picks, seeded with the last two poses received, and the file
continues across the switch. Whatever happens, the frames received are written.
"""
import argparse
import queue
import sys
import threading
import time

import motion_client as mc

pb = mc.motion_pb2


class Leg:
    """One Stream call. Requests go through a queue, so steering can be sent at any time."""

    def __init__(self, stub, open_session):
        self.requests = queue.Queue()
        self.requests.put(pb.StreamRequest(open=open_session))
        self.responses = stub.Stream(iter(self.requests.get, None))

    def send(self, **command):
        self.requests.put(pb.StreamRequest(**command))

    def close(self):
        self.requests.put(None)  # half-close


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--server", default="localhost:50051",
                   help="HOST:PORT, or ipv4:HOST:PORT,HOST:PORT with --lb-policy round_robin")
    p.add_argument("--lb-policy", default="", help="e.g. round_robin (default: gRPC's pick_first)")
    p.add_argument("--frames", type=int, default=240)
    p.add_argument("--fps", type=float, default=30)
    p.add_argument("--rng-seed", type=int, default=0)
    p.add_argument("--reconnect", type=int, default=0, help="reopen up to N times on UNAVAILABLE")
    p.add_argument("--out", required=True, help="BVH file to write")
    a = p.parse_args()
    if a.frames <= 0:
        p.error("--frames must be > 0")

    stub = mc.motion_pb2_grpc.MotionSynthesisStub(mc.channel(a.server, a.lb_policy))
    open_session = pb.OpenSession(fps=a.fps, max_frames=a.frames, rng_seed=a.rng_seed)
    header, frames = None, []
    base, last_index, dropped, noise = 0, -1, 0, 1.0
    steering = {a.frames // 4: "pause", a.frames // 2: "reseed", 3 * a.frames // 4: "noise"}

    def steer(leg):
        nonlocal noise
        what = steering.pop(len(frames), None)
        if what == "pause":
            leg.send(pause=pb.Pause())
            threading.Timer(0.5, lambda: leg.send(resume=pb.Resume())).start()
        elif what == "reseed":
            leg.send(reseed=pb.Reseed(seed=pb.Seed(random=pb.RandomSeed())))
        elif what == "noise":
            noise = 0.5
            leg.send(set_noise_scale=pb.SetNoiseScale(noise_scale=noise))
        if what:
            print(f"{what} after {len(frames)} frames", file=sys.stderr)

    def write():
        with open(a.out, "w") as f:
            f.write(mc.bvh_text(header.skeleton, frames, header.model_fps))

    for attempt in range(a.reconnect + 1):
        leg = Leg(stub, open_session)
        try:
            for msg in leg.responses:
                if msg.HasField("header"):
                    h = msg.header
                    print(f"session {h.session_id} model {h.model_version}", file=sys.stderr)
                    if header and len(h.value_names) != len(header.value_names):
                        leg.close()
                        sys.exit("the new session's skeleton differs from the old one's")
                    header = header or h
                elif msg.HasField("frame"):
                    if frames and attempt > 0 and msg.frame.index == 0:
                        continue  # the seed pose we sent, already written
                    index = base + msg.frame.index
                    dropped += max(0, index - last_index - 1)  # paced frames the server dropped
                    last_index = index
                    frames.append(list(msg.frame.values))
                    steer(leg)
                elif msg.HasField("end"):
                    leg.close()
            break
        except mc.grpc.RpcError as e:
            leg.close()
            if e.code() != mc.grpc.StatusCode.UNAVAILABLE or attempt == a.reconnect:
                if frames:
                    write()
                    print(f"stream ended early; wrote the {len(frames)} frames received to {a.out}",
                          file=sys.stderr)
                return mc.fail("stream", e)
            print(f"stream: UNAVAILABLE after {len(frames)} frames; reconnecting "
                  f"({attempt + 1} of {a.reconnect})", file=sys.stderr)
            if frames:
                # Continue from the last pose; its frame 0 is that pose, skipped above.
                seed = pb.Seed(pose=pb.PoseSeed(values=frames[-1],
                                                previous_values=frames[-2] if len(frames) > 1 else []))
                open_session = pb.OpenSession(fps=a.fps, max_frames=a.frames - last_index, seed=seed,
                                              rng_seed=header.rng_seed, noise_scale=noise)
                base = last_index
            time.sleep(min(2.0, 0.2 * (attempt + 1)))
    write()
    print(f"wrote {len(frames)} frames to {a.out}", file=sys.stderr)
    if dropped:
        print(f"{dropped} frames dropped (reader too slow)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
