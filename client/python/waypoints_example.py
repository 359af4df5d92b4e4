#!/usr/bin/env python3
"""Steers characters of a steerable model (ModelDetail.control) to points on the ground.

    client/python/generate_stubs.sh
    python3 client/python/waypoints_example.py --model bandai --waypoints 0,4 4,4 4,0 --out path.bvh
    python3 client/python/waypoints_example.py --model bandai --crowd 6 --out-dir crowd

One character walks through the waypoints (x,z in metres on the output's ground plane, relative to
where it starts) in order; with
--crowd N, N characters on one StreamGroup call each walk to a target of their own on a circle of
--radius metres around where they start. The client does what a game does: each frame it reads
the character's root position and sends `set_control` with the heading towards its target when
that heading has moved by more than 5 degrees; a character within 0.5 m of its last target is
stopped. Writes BVH files and prints whether each character arrived.
"""
import argparse
import math
import os
import queue
import sys

import motion_client as mc

pb = mc.motion_pb2
ARRIVED_M = 0.5
RESTEER_DEG = 5.0


class Walker:
    """One character: its targets (relative to where it starts), the frames received and the
    last heading asked."""

    def __init__(self, targets):
        self.targets, self.frames, self.asked, self.done = list(targets), [], None, False
        self.started = False

    def on_frame(self, header, frame):
        """The command to send after this frame (set_control, stop) or None."""
        self.frames.append(list(frame.values))
        names = list(header.skeleton.channel_names)
        root = header.skeleton.joint_names[0]
        unit = header.skeleton.unit_metres
        x = frame.values[names.index(f"{root}.Xposition")] * unit
        z = frame.values[names.index(f"{root}.Zposition")] * unit
        if not self.started:  # the seed pose stands where its take stood: targets are relative
            self.targets = [(tx + x, tz + z) for tx, tz in self.targets]
            self.started = True
        while self.targets and math.hypot(self.targets[0][0] - x, self.targets[0][1] - z) < ARRIVED_M:
            self.targets.pop(0)
        if not self.targets:
            self.done = True
            return pb.StreamRequest(stop=pb.Stop())
        tx, tz = self.targets[0]
        heading = math.degrees(math.atan2(tx - x, tz - z))  # 0 = +z, counterclockwise seen from above
        if self.asked is not None and abs((heading - self.asked + 180) % 360 - 180) < RESTEER_DEG:
            return None
        self.asked = heading
        return pb.StreamRequest(set_control=pb.SetControl(control=pb.Control(heading_deg=heading)))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--server", default="localhost:50051")
    p.add_argument("--model", default="", help="a steerable model version (default: active)")
    p.add_argument("--waypoints", nargs="*", default=["0,4", "4,4", "4,0"], help="x,z in metres")
    p.add_argument("--crowd", type=int, default=0, help="N characters walking to targets of their own")
    p.add_argument("--radius", type=float, default=6.0)
    p.add_argument("--frames", type=int, default=900, help="at most, per character")
    p.add_argument("--fps", type=float, default=30)
    p.add_argument("--out", default="path.bvh")
    p.add_argument("--out-dir", default="crowd")
    a = p.parse_args()
    stub = mc.motion_pb2_grpc.MotionSynthesisStub(mc.channel(a.server))
    count = max(a.crowd, 1)
    if a.crowd:
        walkers = [Walker([(a.radius * math.sin(2 * math.pi * k / count),
                            a.radius * math.cos(2 * math.pi * k / count))]) for k in range(count)]
    else:
        walkers = [Walker([tuple(float(v) for v in w.split(",")) for w in a.waypoints])]
    requests = queue.Queue()
    requests.put(pb.GroupRequest(commands=[
        pb.GroupCommand(key=k, command=pb.StreamRequest(open=pb.OpenSession(
            model_version=a.model, fps=a.fps, max_frames=a.frames, rng_seed=40 + k)))
        for k in range(count)]))
    headers, running = {}, set(range(count))
    try:
        for response in stub.StreamGroup(iter(requests.get, None)):
            commands = []
            for e in response.events:
                if e.HasField("header"):
                    headers[e.key] = e.header
                    if not e.header.HasField("control_range"):
                        sys.exit(f"model {e.header.model_version} is not steerable (ModelDetail.control)")
                elif e.HasField("frame"):
                    command = walkers[e.key].on_frame(headers[e.key], e.frame)
                    if command is not None:
                        commands.append(pb.GroupCommand(key=e.key, command=command))
                elif e.HasField("error"):
                    print(f"character {e.key}: refused: {e.error.message}", file=sys.stderr)
                elif e.HasField("end"):
                    running.discard(e.key)
            if commands:
                requests.put(pb.GroupRequest(commands=commands))
            if not running:
                requests.put(None)
    except mc.grpc.RpcError as e:
        return mc.fail("stream group", e)
    if a.crowd:
        os.makedirs(a.out_dir, exist_ok=True)
    for k, w in enumerate(walkers):
        path = os.path.join(a.out_dir, f"character_{k:03d}.bvh") if a.crowd else a.out
        with open(path, "w") as f:
            f.write(mc.bvh_text(headers[k].skeleton, w.frames, headers[k].model_fps))
        state = "arrived" if w.done else f"{len(w.targets)} target(s) not reached"
        print(f"{path}: {len(w.frames)} frames, {state}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
