"""The real Prometheus (Debian's package) scrapes a real motion-server with deploy/prometheus.yml:
the config passes `promtool check config`, a live /metrics passes `promtool check metrics`, and
the frames counter read back through Prometheus's query API is what the server streamed."""
import json
import os
import subprocess
import urllib.parse

from harness import Harness, SOURCE_DIR, eventually, free_port, http_get

FRAMES = 45


def promtool(*args, text=None):
    r = subprocess.run(["promtool", *args], input=text, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"promtool {' '.join(args)}:\n{r.stdout}{r.stderr}"


def main():
    config = os.path.join(SOURCE_DIR, "deploy", "prometheus.yml")
    promtool("check", "config", config)
    with Harness("prometheus") as h:
        server = h.start_server()
        r = h.ctl(server.address, "stream", "--frames", str(FRAMES), "--rng-seed", "3")
        assert r.returncode == 0, r.stderr
        promtool("check", "metrics", text=h.metrics(server))

        # The checked config, pointed at this server's metrics port.
        target = f"127.0.0.1:{server.metrics_port}"
        with open(config) as f:
            local = f.read().replace("localhost:9464", target)
        assert target in local, "deploy/prometheus.yml no longer targets localhost:9464"
        with open(h.path("prometheus.yml"), "w") as f:
            f.write(local)
        port = free_port()
        prometheus = h.start(["prometheus", f"--config.file={h.path('prometheus.yml')}",
                              f"--web.listen-address=127.0.0.1:{port}",
                              f"--storage.tsdb.path={h.path('tsdb')}"], "prometheus.log")

        def query(expr):
            assert prometheus.poll() is None, h.log(prometheus)
            url = f"http://127.0.0.1:{port}/api/v1/query?" + urllib.parse.urlencode({"query": expr})
            try:
                body = json.loads(http_get(url))
            except OSError:
                return None  # not listening yet
            assert body["status"] == "success", body
            return body["data"]["result"]

        result = eventually(lambda: query("motion_frames_generated_total"), 120,
                            "Prometheus to scrape motion-server")
        assert len(result) == 1, result
        assert result[0]["metric"]["job"] == "motion-server-local", result
        assert result[0]["metric"]["instance"] == target, result
        assert float(result[0]["value"][1]) == FRAMES, result
        up = query("up")
        assert [float(s["value"][1]) for s in up] == [1.0], up
        print(f"prometheus read motion_frames_generated_total = {FRAMES} from {target}")


if __name__ == "__main__":
    main()
