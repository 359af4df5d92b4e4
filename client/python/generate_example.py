#!/usr/bin/env python3
"""A batch Generate: COUNT sequences of FRAMES frames, each written as a BVH file.

    client/python/generate_stubs.sh
    python3 client/python/generate_example.py --server localhost:50051 --count 4 --frames 300 --out-dir clips
"""
import argparse
import os
import sys

import motion_client as mc


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--server", default="localhost:50051")
    p.add_argument("--count", type=int, default=4)
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--rng-seed", type=int, default=0, help="noise seed of sequence 0 (0: server picks)")
    p.add_argument("--out-dir", default=".")
    a = p.parse_args()
    os.makedirs(a.out_dir, exist_ok=True)
    stub = mc.motion_pb2_grpc.MotionSynthesisStub(mc.channel(a.server))
    request = mc.motion_pb2.GenerateRequest(count=a.count, frames=a.frames, rng_seed=a.rng_seed,
                                            format=mc.motion_pb2.OUTPUT_FORMAT_CHANNELS, bvh=True)
    written = 0
    try:
        for msg in stub.Generate(request, timeout=600):
            if msg.HasField("header"):
                print(f"model {msg.header.model_version}, rng seed {msg.header.rng_seed}", file=sys.stderr)
            elif msg.HasField("sequence"):
                path = os.path.join(a.out_dir, f"sequence_{msg.sequence.index:03d}.bvh")
                with open(path, "w") as f:
                    f.write(msg.sequence.bvh)
                print(path)
                written += 1
    except mc.grpc.RpcError as e:
        return mc.fail("generate", e)
    print(f"wrote {written} BVH files to {a.out_dir}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
