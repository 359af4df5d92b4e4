"""deploy/fetch-data.sh against a local file:// mirror built from ../shared/data, laid out as
raw.githubusercontent.com is (REPO/COMMIT/PATH): a corrupted file is refused and leaves no
index.tsv; a run killed mid-way leaves nothing half-written under a final name; a re-run resumes
part files (a true prefix is continued, a wrong one started over) and completes a data root that
motion-data reads as it reads ../shared/data. The manifest in the repository must also be the one
../shared/data records."""
import csv
import filecmp
import hashlib
import os
import signal
import subprocess

from harness import BINARY_DIR, DATA_DIR, SOURCE_DIR, Harness, eventually

MANIFEST = os.path.join(SOURCE_DIR, "deploy", "data", "cmu")
SCRIPT = os.path.join(SOURCE_DIR, "deploy", "fetch-data.sh")


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def final_files(root):
    """Every file under root/cmu except part files, relative to root/cmu."""
    out = set()
    for d, _, names in os.walk(os.path.join(root, "cmu")):
        out |= {os.path.relpath(os.path.join(d, n), os.path.join(root, "cmu"))
                for n in names if not n.endswith(".part")}
    return out


def main():
    for name in ("index.tsv", "sources.tsv", "LICENSE-CMU.txt"):
        assert filecmp.cmp(os.path.join(MANIFEST, name), os.path.join(DATA_DIR, "cmu", name),
                           shallow=False), f"deploy/data/cmu/{name} differs from {DATA_DIR}/cmu/{name}"
    with open(os.path.join(MANIFEST, "sources.tsv")) as f:
        rows = {r["file"]: r for r in csv.DictReader(f, delimiter="\t")}
    data_files = set(rows)
    meta = {"index.tsv", "sources.tsv", "LICENSE-CMU.txt"}

    with Harness("fetch-data") as h:
        mirror, dest = h.path("mirror"), h.path("dest")
        corrupt, prefix, wrong = "asfamc/07/07_01.amc", "mb/01/01_03.bvh", "daz/02/02_01.bvh"

        def mirror_path(file):
            r = rows[file]
            return os.path.join(mirror, r["source_repo"], r["commit"], r["source_path"])

        for file in rows:
            os.makedirs(os.path.dirname(mirror_path(file)), exist_ok=True)
            if file != corrupt:
                os.symlink(os.path.join(DATA_DIR, "cmu", file), mirror_path(file))
        with open(os.path.join(DATA_DIR, "cmu", corrupt), "rb") as f:
            content = bytearray(f.read())
        content[len(content) // 2] ^= 0x01  # one bit flipped
        with open(mirror_path(corrupt), "wb") as f:
            f.write(content)
        env = dict(os.environ, MOTION_DATA_MIRROR="file://" + mirror)

        def fetch():
            return subprocess.run(["bash", SCRIPT, dest], env=env, capture_output=True, text=True,
                                  timeout=600)

        usage = subprocess.run(["bash", SCRIPT], capture_output=True, text=True, timeout=60)
        assert usage.returncode == 2 and "usage" in usage.stderr, usage

        # A corrupted file is refused: not kept, no part left, no index.tsv.
        r = fetch()
        assert r.returncode == 1, r
        assert f"{corrupt}: sha256" in r.stderr and "refused" in r.stderr, r.stderr
        assert final_files(dest) == data_files - {corrupt}, final_files(dest) ^ data_files
        assert not os.path.exists(os.path.join(dest, "cmu", corrupt + ".part"))
        print("corrupted file refused:", r.stderr.strip().splitlines()[0])

        # The mirror is repaired; a run is killed mid-way: whatever has its final name is valid.
        os.remove(mirror_path(corrupt))
        os.symlink(os.path.join(DATA_DIR, "cmu", corrupt), mirror_path(corrupt))
        mb = [f for f in rows if f.startswith("mb/")]
        for file in mb:
            os.remove(os.path.join(dest, "cmu", file))
        run = h.start(["bash", SCRIPT, dest], "killed.log", env)
        eventually(lambda: len(final_files(dest) & set(mb)) >= 10, 120, "10 files fetched")
        os.killpg(run.pid, signal.SIGKILL)
        run.wait()
        for file in final_files(dest):
            assert sha256(os.path.join(dest, "cmu", file)) == rows[file]["sha256"], file
        assert not os.path.exists(os.path.join(dest, "cmu", "index.tsv"))

        # Part files as interrupted downloads leave them: a true prefix, and bytes of something else.
        for file, part in ((prefix, content_prefix(DATA_DIR, prefix)), (wrong, b"not motion\n" * 500)):
            target = os.path.join(dest, "cmu", file)
            if os.path.exists(target):
                os.remove(target)
            with open(target + ".part", "wb") as f:
                f.write(part)
        r = fetch()
        assert r.returncode == 0, r
        assert f"{prefix}: resuming after {len(content_prefix(DATA_DIR, prefix))} bytes" in r.stderr, r.stderr
        assert f"{wrong}: resuming after" in r.stderr, r.stderr
        assert f"{wrong}: the part file was not a prefix" in r.stderr, r.stderr
        assert f"{prefix}: the part file" not in r.stderr, r.stderr
        assert final_files(dest) == data_files | meta
        for file in rows:
            assert sha256(os.path.join(dest, "cmu", file)) == rows[file]["sha256"], file
        assert filecmp.cmp(os.path.join(dest, "cmu", "index.tsv"), os.path.join(MANIFEST, "index.tsv"),
                           shallow=False)
        print("re-run:", r.stdout.strip())

        # The fetched root reads as the original does.
        inspect = os.path.join(BINARY_DIR, "model", "tools", "motion-data")
        ours, theirs = (subprocess.run([inspect, "inspect", os.path.join(root, "cmu")], capture_output=True,
                                       text=True, timeout=120, check=True).stdout.split("\n", 1)[1]
                        for root in (dest, DATA_DIR))
        assert ours == theirs, "motion-data inspect differs between the fetched root and ../shared/data"


def content_prefix(root, file):
    with open(os.path.join(root, "cmu", file), "rb") as f:
        data = f.read()
    return data[:len(data) // 3]


if __name__ == "__main__":
    main()
