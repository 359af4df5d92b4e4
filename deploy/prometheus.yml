# Prometheus scrape config for a motion-server on this machine (metrics on :9464/metrics).
#   prometheus --config.file=deploy/prometheus.yml
# Checked in CI with Debian's prometheus/promtool (tests/ops/prometheus_test.py). The Kubernetes
# config is deploy/prometheus-k8s.yml.
global:
  scrape_interval: 5s
  evaluation_interval: 15s

scrape_configs:
  - job_name: motion-server-local
    static_configs:
      - targets: ["localhost:9464"]
