"""Every metric deploy/grafana-dashboard.json queries is one a live motion-server exports, and
every label it groups by is exported or added by the scrape configs, so a renamed metric or
label cannot silently empty a panel."""
import json
import os
import re

from harness import Harness, SOURCE_DIR

# Labels Prometheus adds at scrape time (deploy/prometheus-k8s.yml adds pod).
SCRAPE_LABELS = {"job", "instance", "pod"}
KEYWORDS = {"by", "without", "on", "ignoring", "group_left", "group_right", "offset", "bool",
            "and", "or", "unless", "inf", "nan"}


def expressions(dashboard):
    def walk(panels):
        for p in panels:
            yield from (t["expr"] for t in p.get("targets", []) if "expr" in t)
            yield from walk(p.get("panels", []))
    yield from walk(dashboard["panels"])
    for var in dashboard.get("templating", {}).get("list", []):
        if var.get("type") == "query":
            q = var.get("query")
            yield q["query"] if isinstance(q, dict) else q


def names_and_groupings(expr):
    """(metric names, labels named in by/without/on/ignoring) of one PromQL expression."""
    grouped = set()
    for m in re.finditer(r"\b(?:by|without|on|ignoring|group_left|group_right)\s*\(([^)]*)\)", expr):
        grouped |= {l.strip() for l in m.group(1).split(",") if l.strip()}
    bare = re.sub(r'"(?:[^"\\]|\\.)*"', "", expr)                  # strings
    bare = re.sub(r"\{[^}]*\}|\[[^\]]*\]", "", bare)                # matchers, ranges
    bare = re.sub(r"\b(?:by|without|on|ignoring|group_left|group_right)\s*\([^)]*\)", "", bare)
    names = {m.group(1) for m in re.finditer(r"\b([a-zA-Z_:][a-zA-Z0-9_:]*)\b(?!\s*\()", bare)}
    return names - KEYWORDS, grouped


def exported(metrics_text):
    """Sample names and family names (# TYPE) of Prometheus text, and every label name seen."""
    names, labels = set(), set()
    for line in metrics_text.splitlines():
        if line.startswith("# TYPE "):
            names.add(line.split()[2])
        elif line and not line.startswith("#"):
            m = re.match(r"([a-zA-Z_:][a-zA-Z0-9_:]*)(\{([^}]*)\})?", line)
            names.add(m.group(1))
            labels |= set(re.findall(r'([a-zA-Z_][a-zA-Z0-9_]*)="', m.group(3) or ""))
    return names, labels


def main():
    with open(os.path.join(SOURCE_DIR, "deploy", "grafana-dashboard.json")) as f:
        dashboard = json.load(f)
    exprs = list(expressions(dashboard))
    assert exprs, "the dashboard has no queries"
    with Harness("dashboard") as h:
        server = h.start_server()
        # Every family gets samples: a stream that ends, a paced one, a batch, an error.
        assert h.ctl(server.address, "stream", "--frames", "10").returncode == 0
        assert h.ctl(server.address, "stream", "--frames", "5", "--fps", "30").returncode == 0
        assert h.ctl(server.address, "generate", "--count", "1", "--frames", "5",
                     "--out-dir", h.path("clips")).returncode == 0
        assert h.ctl(server.address, "stream", "--model", "no-such-model").returncode == 2
        names, labels = exported(h.metrics(server))
    missing = []
    for expr in exprs:
        used, grouped = names_and_groupings(expr)
        missing += [f"metric {n} in: {expr}" for n in sorted(used - names)]
        missing += [f"label {l} in: {expr}" for l in sorted(grouped - labels - SCRAPE_LABELS)]
    assert not missing, "the dashboard names what the server does not export:\n" + "\n".join(missing)
    print(f"{len(exprs)} dashboard queries; every metric and label they name is exported")


if __name__ == "__main__":
    main()
