"""BVH reading and frame-to-frame steps, to tell a continuous motion from a jump. A step between
two frames is (the mean change of the rotation channels in degrees, wrapped to +-180; the largest
change of a position channel in the file's units). The mean, not the largest, rotation change:
one Euler channel of real capture flips by ~175 degrees near gimbal lock while the pose barely
moves."""
import csv
import json
import os

SHIPPED_MANIFEST = os.path.join(os.path.dirname(__file__), "..", "..", "models", "default", "manifest.json")


def read_bvh(path):
    """(channel names as JOINT.CHANNEL, frame time in seconds, frames as lists of floats)."""
    with open(path) as f:
        lines = f.read().splitlines()
    names, joints = [], []
    i = 0
    while not lines[i].strip().startswith("MOTION"):
        words = lines[i].split()
        if words and words[0] in ("ROOT", "JOINT"):
            joints.append(words[1])
        elif words and words[0] == "End":
            joints.append(None)
        elif words and words[0] == "CHANNELS":
            names += [f"{joints[-1]}.{c}" for c in words[2:]]
        i += 1
    frames = int(lines[i + 1].split(":")[1])
    frame_time = float(lines[i + 2].split(":")[1])
    rows = [[float(v) for v in line.split()] for line in lines[i + 3:i + 3 + frames]]
    assert len(rows) == frames and all(len(r) == len(names) for r in rows), f"{path}: ragged MOTION"
    return names, frame_time, rows


def step(names, a, b):
    """(mean rotation change in degrees, largest position change) from frame a to frame b."""
    rot, pos, rotations = 0.0, 0.0, 0
    for name, x, y in zip(names, a, b):
        d = y - x
        if name.endswith("rotation"):
            rot += abs((d + 180.0) % 360.0 - 180.0)
            rotations += 1
        else:
            pos = max(pos, abs(d))
    return rot / max(1, rotations), pos


def largest_steps(names, rows):
    steps = [step(names, a, b) for a, b in zip(rows, rows[1:])]
    return max(s[0] for s in steps), max(s[1] for s in steps)


def real_largest_steps(data_dir, fps, labels=("walk", "run"), release=None):
    """The largest steps of the real motion the model learnt (index.tsv rows of `release`, by
    default the shipped model's, with `labels`), resampled to `fps` by taking every n-th frame;
    frame 0 (a T-pose) is dropped."""
    if release is None:
        with open(SHIPPED_MANIFEST) as f:
            release = json.load(f)["config"]["data"]["release"]
    rot = pos = 0.0
    with open(os.path.join(data_dir, "cmu", "index.tsv")) as f:
        rows = [r for r in csv.DictReader(f, delimiter="\t")
                if r["release"] == release and r["label"] in labels]
    assert rows, f"no {release} {labels} rows in {data_dir}/cmu/index.tsv"
    for r in rows:
        names, frame_time, frames = read_bvh(os.path.join(data_dir, "cmu", r["file"]))
        every = max(1, round(1.0 / (fps * frame_time)))
        r_rot, r_pos = largest_steps(names, frames[1::every])
        rot, pos = max(rot, r_rot), max(pos, r_pos)
    return rot, pos


def check_switch(names, rows, at, real):
    """Asserts that the step from rows[at - 1] (the last frame before a reconnection) to rows[at]
    is no larger than `real` (real_largest_steps)."""
    before, across = step(names, rows[at - 2], rows[at - 1]), step(names, rows[at - 1], rows[at])
    print(f"step before the switch {before[0]:.2f} deg {before[1]:.3f}; across it "
          f"{across[0]:.2f} deg {across[1]:.3f}; real motion's largest {real[0]:.2f} deg {real[1]:.3f}")
    assert across[0] <= real[0] and across[1] <= real[1], (across, real)
