# Prometheus scrape config inside Kubernetes: every motion-server pod (label app=motion-server,
# annotated prometheus.io/scrape=true, see k8s/deployment.yaml), one series set per pod.
# Needs a Prometheus built with Kubernetes service discovery: upstream release binaries or the
# prom/prometheus image (any 2.x). Debian's `prometheus` package is built without it and rejects
# this file ("field kubernetes_sd_configs not found"), so CI checks deploy/prometheus.yml instead.
global:
  scrape_interval: 5s
  evaluation_interval: 15s

scrape_configs:
  - job_name: motion-server
    kubernetes_sd_configs:
      - role: pod
    relabel_configs:
      - source_labels: [__meta_kubernetes_pod_label_app]
        regex: motion-server
        action: keep
      - source_labels: [__meta_kubernetes_pod_annotation_prometheus_io_scrape]
        regex: "true"
        action: keep
      - source_labels: [__address__, __meta_kubernetes_pod_annotation_prometheus_io_port]
        regex: ([^:]+)(?::\d+)?;(\d+)
        replacement: $1:$2
        target_label: __address__
      - source_labels: [__meta_kubernetes_pod_name]
        target_label: pod
