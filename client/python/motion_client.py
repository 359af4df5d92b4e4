"""Shared by the Python examples: the generated motion.v1 modules, a channel, BVH text.

The modules come from generate_stubs.sh, in client/python/gen or $MOTION_PYTHON_STUBS."""
import os
import sys

sys.path.insert(0, os.environ.get("MOTION_PYTHON_STUBS",
                                  os.path.join(os.path.dirname(os.path.abspath(__file__)), "gen")))
try:
    import grpc
    from motion.v1 import motion_pb2, motion_pb2_grpc  # noqa: F401 (the examples use them from here)
except ImportError as e:
    sys.exit(f"{e}: run client/python/generate_stubs.sh first (needs python3-grpcio, python3-protobuf)")


def channel(target, lb_policy=""):
    """An insecure channel to `target` (HOST:PORT, or e.g. ipv4:A:1,B:2 with lb_policy
    round_robin to balance over several replicas); large Generate messages allowed."""
    options = [("grpc.max_receive_message_length", -1)]
    if lb_policy:
        options.append(("grpc.lb_policy_name", lb_policy))
    return grpc.insecure_channel(target, options=options)


def bvh_text(header_skeleton, frames, fps):
    """A BVH file: the session's HIERARCHY, then one MOTION line per frame of channel values."""
    hierarchy = header_skeleton.bvh_hierarchy
    lines = [hierarchy.rstrip("\n"), "MOTION", f"Frames: {len(frames)}", f"Frame Time: {1.0 / fps:.7f}"]
    lines += [" ".join(f"{v:.6g}" for v in f) for f in frames]
    return "\n".join(lines) + "\n"


def fail(what, error):
    """Exit codes as motionctl's: 2 bad request, 3 server refused or unreachable, 1 otherwise."""
    code = error.code()
    print(f"{what}: {code.name}: {error.details()}", file=sys.stderr)
    if code in (grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.NOT_FOUND,
                grpc.StatusCode.FAILED_PRECONDITION):
        return 2
    if code in (grpc.StatusCode.RESOURCE_EXHAUSTED, grpc.StatusCode.UNAVAILABLE,
                grpc.StatusCode.DEADLINE_EXCEEDED):
        return 3
    return 1
