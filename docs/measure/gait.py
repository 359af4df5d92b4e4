#!/usr/bin/env python3
"""Gait numbers of mb-skeleton BVH files (generated or real), by forward kinematics, over
0-4 / 4-10 / 10-20 s (windows past a file's end are left out):
  speed  the root's progression speed, m/s: planar displacement over 1 s (sway does not count)
  hips   the root's height, file units (1 unit = 5.6444 cm)
  toe    the lower toe joint's height (LeftToeBase, RightToeBase), units: a foot that hovers
         or a crouching stride raises it (real mb walks 0.6-0.8, runs 1.1-1.2)
  arms   the hands' mean height relative to the upper arms (LeftHand - LeftArm, the same on the
         right), units: raised arms come near 0 (real walks -6.9 to -8.0, runs -5.1 to -5.8)
One line per file, or with --mean one line of means over all files.
Needs numpy (Debian: python3-numpy, installed by deploy/setup.sh)."""
import sys

import numpy as np

UNIT_M = 0.056444  # metres per mb file unit
WINDOWS = ((0, 4), (4, 10), (10, 20))


def parse(path):
    toks = open(path).read().split()
    i, joints, stack = 0, [], []
    while toks[i] != 'MOTION':
        t = toks[i]
        if t in ('ROOT', 'JOINT', 'End'):
            joints.append({'name': toks[i + 1] if t != 'End' else None,
                           'parent': stack[-1] if stack else -1, 'channels': []})
            i += 2
        elif t == '{':
            stack.append(len(joints) - 1)
            i += 1
        elif t == '}':
            stack.pop()
            i += 1
        elif t == 'OFFSET':
            joints[-1]['offset'] = np.array([float(x) for x in toks[i + 1:i + 4]])
            i += 4
        elif t == 'CHANNELS':
            n = int(toks[i + 1])
            joints[-1]['channels'] = toks[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    frames, frame_time = int(toks[i + 2]), float(toks[i + 5])
    return joints, frame_time, np.array(toks[i + 6:], float).reshape(frames, -1)


def rotation(axis, degrees):
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    r = np.tile(np.eye(3), (len(a), 1, 1))
    i, j = {'X': (1, 2), 'Y': (2, 0), 'Z': (0, 1)}[axis]
    r[:, i, i], r[:, j, j], r[:, i, j], r[:, j, i] = c, c, -s, s
    return r


def positions(joints, values):
    """World position (frames, 3) of every named joint; BVH channels rotate in file order."""
    col, pos, rot = 0, {}, {}
    for k, joint in enumerate(joints):
        channels = joint['channels']
        v = values[:, col:col + len(channels)]
        col += len(channels)
        t = np.tile(joint['offset'], (len(values), 1))
        r = np.tile(np.eye(3), (len(values), 1, 1))
        for c, name in enumerate(channels):
            if name.endswith('position'):
                t[:, 'XYZ'.index(name[0])] += v[:, c]
            else:
                r = r @ rotation(name[0], v[:, c])
        p = joint['parent']
        pos[k] = t if p < 0 else pos[p] + np.einsum('fij,fj->fi', rot[p], t)
        rot[k] = r if p < 0 else rot[p] @ r
    return {j['name']: pos[k] for k, j in enumerate(joints) if j['name']}


def gait(path):
    """Per window: (speed, hips, toe, arms)."""
    joints, frame_time, values = parse(path)
    p = positions(joints, values)
    fps, frames = 1 / frame_time, len(values)
    toe = np.minimum(p['LeftToeBase'][:, 1], p['RightToeBase'][:, 1])
    arms = (p['LeftHand'][:, 1] - p['LeftArm'][:, 1] + p['RightHand'][:, 1] - p['RightArm'][:, 1]) / 2
    n = int(round(fps))
    planar = p['Hips'][:, [0, 2]]
    speed = np.full(frames, np.nan)
    speed[:frames - n] = np.linalg.norm(planar[n:] - planar[:-n], axis=1) * UNIT_M
    out = []
    for a, b in WINDOWS:
        s = slice(int(a * fps), min(int(b * fps), frames))
        if s.start + n >= frames:
            break
        out.append((np.nanmean(speed[s]), p['Hips'][s, 1].mean(), toe[s].mean(), arms[s].mean()))
    return out


def line(windows):
    return ' | '.join(f'{a}-{b} s: speed {w[0]:.2f} hips {w[1]:.1f} toe {w[2]:.2f} arms {w[3]:.2f}'
                      for (a, b), w in zip(WINDOWS, windows))


def main(argv):
    mean = '--mean' in argv
    files = [a for a in argv if a != '--mean']
    results = [gait(f) for f in files]
    if not mean:
        for f, r in zip(files, results):
            print(f.split('/')[-1], line(r))
        return
    depth = min(len(r) for r in results)
    print(line([tuple(np.mean([r[w][k] for r in results]) for k in range(4)) for w in range(depth)]))


if __name__ == '__main__':
    main(sys.argv[1:])
