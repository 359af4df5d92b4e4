#!/usr/bin/env python3
"""A crowd on one StreamGroup call: CHARACTERS paced sessions, each written as a BVH file.

    client/python/generate_stubs.sh
    python3 client/python/group_example.py --server localhost:50051 --characters 8 --frames 300 --out-dir crowd

Each character is a session of its own (its own seed, noise and, here, the one at key 0 stopped
half way), all on one stream: the server sends the frames one step makes for the group in one
message, which is what a game server's tick wants (docs/API.md, StreamGroup). Prints how many
frames each message carried.
"""
import argparse
import collections
import os
import queue
import sys

import motion_client as mc

pb = mc.motion_pb2


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--server", default="localhost:50051")
    p.add_argument("--characters", type=int, default=8)
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--fps", type=float, default=30)
    p.add_argument("--out-dir", default=".")
    a = p.parse_args()
    if a.characters < 1 or a.frames < 2:
        p.error("--characters must be >= 1 and --frames >= 2")
    os.makedirs(a.out_dir, exist_ok=True)
    stub = mc.motion_pb2_grpc.MotionSynthesisStub(mc.channel(a.server))
    requests = queue.Queue()
    requests.put(pb.GroupRequest(commands=[
        pb.GroupCommand(key=k, command=pb.StreamRequest(
            open=pb.OpenSession(fps=a.fps, max_frames=a.frames, rng_seed=100 + k)))
        for k in range(a.characters)]))
    headers, frames, running = {}, collections.defaultdict(list), set(range(a.characters))
    last_index, dropped = {}, collections.Counter()  # paced frames the server dropped, by key
    per_message = collections.Counter()
    try:
        for msg in stub.StreamGroup(iter(requests.get, None)):
            n = 0
            for e in msg.events:
                if e.HasField("header"):
                    headers[e.key] = e.header
                elif e.HasField("frame"):
                    dropped[e.key] += max(0, e.frame.index - last_index.get(e.key, -1) - 1)
                    last_index[e.key] = e.frame.index
                    frames[e.key].append(list(e.frame.values))
                    n += 1
                    if e.key == 0 and len(frames[0]) == a.frames // 2:
                        requests.put(pb.GroupRequest(commands=[
                            pb.GroupCommand(key=0, command=pb.StreamRequest(stop=pb.Stop()))]))
                elif e.HasField("end") or e.HasField("error"):
                    if e.HasField("error"):
                        print(f"character {e.key}: {e.error.message}", file=sys.stderr)
                    running.discard(e.key)
            if n:
                per_message[n] += 1
            if not running:
                requests.put(None)  # half-close: the call ends with OK
    except mc.grpc.RpcError as e:
        return mc.fail("group", e)
    for k, h in sorted(headers.items()):
        path = os.path.join(a.out_dir, f"character_{k:03d}.bvh")
        with open(path, "w") as f:
            f.write(mc.bvh_text(h.skeleton, frames[k], h.model_fps))
        print(f"{path}: {len(frames[k])} frames, {dropped[k]} dropped, session {h.session_id}")
    print("frames per message: " + ", ".join(f"{n} x{c}" for n, c in sorted(per_message.items())),
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
