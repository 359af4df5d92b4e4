#!/usr/bin/env python3
"""A batch Generate: COUNT sequences of FRAMES frames, each written as a BVH (or glTF) file.

    client/python/generate_stubs.sh
    python3 client/python/generate_example.py --server localhost:50051 --count 4 --frames 300 --out-dir clips
    # glTF 2.0 binary files, the motion in place and its root motion beside each as CSV
    python3 client/python/generate_example.py --count 4 --frames 300 --glb --in-place --out-dir clips
"""
import argparse
import os
import sys

import motion_client as mc


def write_sequence(sequence, out_dir, glb):
    """The sequence's file, and its root motion as CSV when it is in place."""
    base = os.path.join(out_dir, f"sequence_{sequence.index:03d}")
    if glb:
        with open(base + ".glb", "wb") as f:
            f.write(sequence.glb)
    else:
        with open(base + ".bvh", "w") as f:
            f.write(sequence.bvh)
    print(base + (".glb" if glb else ".bvh"))
    if sequence.root_motion:
        with open(base + ".root_motion.csv", "w") as f:
            f.write("index,dt,velocity_x,velocity_y,velocity_z,turn_rate\n")
            for i, m in enumerate(sequence.root_motion):
                f.write(f"{i},{m.dt:.9g},{m.velocity_x:.9g},{m.velocity_y:.9g},{m.velocity_z:.9g},"
                        f"{m.turn_rate:.9g}\n")
        print(base + ".root_motion.csv")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--server", default="localhost:50051")
    p.add_argument("--count", type=int, default=4)
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--rng-seed", type=int, default=0, help="noise seed of sequence 0 (0: server picks)")
    p.add_argument("--out-dir", default=".")
    p.add_argument("--glb", action="store_true", help="write glTF 2.0 binary files instead of BVH")
    p.add_argument("--in-place", action="store_true",
                   help="root motion in place: sequence_NNN.root_motion.csv holds what moved the root")
    a = p.parse_args()
    os.makedirs(a.out_dir, exist_ok=True)
    stub = mc.motion_pb2_grpc.MotionSynthesisStub(mc.channel(a.server))
    request = mc.motion_pb2.GenerateRequest(count=a.count, frames=a.frames, rng_seed=a.rng_seed,
                                            format=mc.motion_pb2.OUTPUT_FORMAT_CHANNELS,
                                            bvh=not a.glb, glb=a.glb)
    if a.in_place:
        request.output.root_motion = mc.motion_pb2.ROOT_MOTION_MODE_IN_PLACE
    written = 0
    try:
        for msg in stub.Generate(request, timeout=600):
            if msg.HasField("header"):
                print(f"model {msg.header.model_version}, rng seed {msg.header.rng_seed}", file=sys.stderr)
            elif msg.HasField("sequence"):
                write_sequence(msg.sequence, a.out_dir, a.glb)
                written += 1
    except mc.grpc.RpcError as e:
        return mc.fail("generate", e)
    print(f"wrote {written} {'glTF' if a.glb else 'BVH'} files to {a.out_dir}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
