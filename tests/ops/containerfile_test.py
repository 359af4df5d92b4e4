"""deploy/Containerfile's runtime stage installs every shared library motion-server loads: each
library `ldd` resolves on this (build) machine belongs to a Debian package that the stage's
`apt-get install` list names or pulls in through Depends (apt-cache, offline). A new library
dependency that the image lacks fails here rather than at the container's first start."""
import os
import re
import subprocess

from harness import BINARY_DIR, SOURCE_DIR

def runtime_packages():
    with open(os.path.join(SOURCE_DIR, "deploy", "Containerfile")) as f:
        text = f.read()
    stage = text[text.rindex("\nFROM "):]
    m = re.search(r"apt-get install -y -q --no-install-recommends ((?:[^&\\]|\\\n)+)", stage)
    assert m, "no apt-get install in the Containerfile's last stage"
    return m.group(1).replace("\\\n", " ").split()


def closure(packages):
    """The packages and everything they Depend on, recursively."""
    out = subprocess.run(["apt-cache", "depends", "--recurse", "--important", "--no-recommends",
                          "--no-suggests", "--no-conflicts", "--no-breaks", "--no-replaces",
                          "--no-enhances", *packages], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    names = set(packages)
    for line in out.splitlines():
        names.add(line.split(":", 1)[1].strip() if ":" in line else line.strip())
    return {n.strip("<>") for n in names}


def libraries_packages(binary):
    """{library path: Debian package} of what `binary` loads."""
    ldd = subprocess.run(["ldd", binary], capture_output=True, text=True, timeout=60, check=True).stdout
    libs = [l.split("=>")[1].split()[0] for l in ldd.splitlines() if "=> /" in l]
    # dpkg records a file under /lib or /usr/lib (merged /usr), and alternatives (libblas.so.3)
    # only at their target: ask for every spelling.
    variants = {v: lib for lib in libs for path in (lib, os.path.realpath(lib))
                for v in (path, re.sub(r"^/usr/lib/", "/lib/", path), re.sub(r"^/lib/", "/usr/lib/", path))}
    out = subprocess.run(["dpkg", "-S", *variants], capture_output=True, text=True, timeout=60).stdout
    owner = {}
    for line in out.splitlines():
        package, path = line.split(": ", 1)
        owner[variants[path.strip()]] = package.split(":")[0]
    missing = [lib for lib in libs if lib not in owner]
    assert not missing, f"no Debian package owns {missing}"
    return owner


def main():
    installed = closure(runtime_packages())
    owner = libraries_packages(os.path.join(BINARY_DIR, "server", "motion-server"))
    lacking = sorted({f"{p} ({os.path.basename(lib)})" for lib, p in owner.items()
                      if p not in installed})
    assert not lacking, ("deploy/Containerfile's runtime stage does not install: " + ", ".join(lacking))
    print(f"motion-server loads {len(owner)} libraries; the image installs all "
          f"{len(set(owner.values()))} packages they come from")


if __name__ == "__main__":
    main()
