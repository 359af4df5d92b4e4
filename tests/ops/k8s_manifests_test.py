"""Offline check of deploy/k8s (no cluster: `kubectl --dry-run=client` still asks an API server
for discovery and its OpenAPI schema, so it cannot run in CI). Each manifest must use only
fields of the Kubernetes API listed in SCHEMA below (a subset of the API reference: a typo, or a
field at the wrong level, fails with its path; a real field the manifests start using is added
to SCHEMA). Then what the objects say about each other and about motion-server must hold:
selectors match the pod labels, ports and names refer to what exists, the server flags are ones
`motion-server --help` lists, the ports in its flags are the ones the probes, the Service and the
Prometheus annotations use, the grace period outlasts the shutdown deadline, and the HPA's
metric is one a live server exports."""
import glob
import json
import os
import re
import subprocess

import yaml

from harness import BINARY_DIR, SOURCE_DIR, Harness

MAP = dict   # a free-form map: labels, annotations, resource quantities
NUM = (int, str)
META = {"name": str, "namespace": str, "labels": MAP, "annotations": MAP}
PROBE = {"grpc": {"port": int, "service": str}, "tcpSocket": {"port": NUM},
         "httpGet": {"path": str, "port": NUM}, "exec": {"command": [str]},
         "initialDelaySeconds": int, "periodSeconds": int, "timeoutSeconds": int,
         "failureThreshold": int, "successThreshold": int}
CONTAINER = {"name": str, "image": str, "imagePullPolicy": str, "command": [str], "args": [str],
             "ports": [{"name": str, "containerPort": int, "protocol": str}],
             "env": [{"name": str, "value": str}], "readinessProbe": PROBE,
             "livenessProbe": PROBE, "startupProbe": PROBE,
             "resources": {"requests": MAP, "limits": MAP},
             "volumeMounts": [{"name": str, "mountPath": str, "readOnly": bool, "subPath": str}]}
POD_TEMPLATE = {"metadata": META, "spec": {
    "containers": [CONTAINER], "restartPolicy": str, "terminationGracePeriodSeconds": int,
    "serviceAccountName": str, "nodeSelector": MAP,
    "volumes": [{"name": str, "persistentVolumeClaim": {"claimName": str, "readOnly": bool},
                 "configMap": {"name": str}, "emptyDir": MAP}]}}
SCHEMA = {
    ("apps/v1", "Deployment"): {"spec": {"replicas": int, "selector": {"matchLabels": MAP},
                                         "template": POD_TEMPLATE, "strategy": MAP}},
    ("v1", "Service"): {"spec": {"clusterIP": str, "type": str, "selector": MAP,
                                 "sessionAffinity": str,
                                 "ports": [{"name": str, "port": int, "targetPort": NUM,
                                            "protocol": str}]}},
    ("autoscaling/v2", "HorizontalPodAutoscaler"): {"spec": {
        "scaleTargetRef": {"apiVersion": str, "kind": str, "name": str},
        "minReplicas": int, "maxReplicas": int,
        "metrics": [{"type": str, "pods": {"metric": {"name": str},
                                           "target": {"type": str, "averageValue": NUM}}}],
        "behavior": {"scaleDown": {"stabilizationWindowSeconds": int},
                     "scaleUp": {"stabilizationWindowSeconds": int}}}},
    ("v1", "PersistentVolumeClaim"): {"spec": {"accessModes": [str], "storageClassName": str,
                                               "resources": {"requests": MAP}}},
    ("batch/v1", "Job"): {"spec": {"backoffLimit": int, "ttlSecondsAfterFinished": int,
                                   "activeDeadlineSeconds": int, "template": POD_TEMPLATE}},
}


def check_fields(value, schema, path, errors):
    if isinstance(schema, dict) and schema is not MAP:
        if not isinstance(value, dict):
            errors.append(f"{path}: expected an object")
            return
        for key, v in value.items():
            if key not in schema:
                errors.append(f"{path}.{key}: not a field here")
            else:
                check_fields(v, schema[key], f"{path}.{key}", errors)
    elif isinstance(schema, list):
        if not isinstance(value, list):
            errors.append(f"{path}: expected a list")
            return
        for i, v in enumerate(value):
            check_fields(v, schema[0], f"{path}[{i}]", errors)
    elif not isinstance(value, schema):
        errors.append(f"{path}: {value!r} is not {schema}")


def load():
    objects, errors = [], []
    for path in sorted(glob.glob(os.path.join(SOURCE_DIR, "deploy", "k8s", "*"))):
        name = os.path.relpath(path, SOURCE_DIR)
        if not path.endswith(".yaml"):
            errors.append(f"{name}: only manifests (*.yaml) belong in deploy/k8s")
            continue
        with open(path) as f:
            for i, doc in enumerate(d for d in yaml.safe_load_all(f) if d is not None):
                where = f"{name}[{i}]"
                kind = (doc.get("apiVersion"), doc.get("kind"))
                if kind not in SCHEMA:
                    errors.append(f"{where}: {kind[0]} {kind[1]} is not a known kind")
                    continue
                top = {"apiVersion": str, "kind": str, "metadata": META, **SCHEMA[kind]}
                check_fields(doc, top, where, errors)
                if not doc.get("metadata", {}).get("name"):
                    errors.append(f"{where}: metadata.name is missing")
                doc["_where"] = where
                objects.append(doc)
    return objects, errors


def flag(args, name):
    """The value after `name` in a container's args."""
    return args[args.index(name) + 1] if name in args else None


def port_of(address):
    return int(address.rsplit(":", 1)[1])


def main():
    objects, errors = load()
    assert not errors, "deploy/k8s:\n" + "\n".join(errors)
    by_kind = {}
    for o in objects:
        by_kind.setdefault(o["kind"], {})[o["metadata"]["name"]] = o

    server_help = subprocess.run([os.path.join(BINARY_DIR, "server", "motion-server"), "--help"],
                                 capture_output=True, text=True, timeout=60).stdout
    train_help = subprocess.run([os.path.join(BINARY_DIR, "model", "tools", "motion-train"), "--help"],
                                capture_output=True, text=True, timeout=60).stdout
    helps = {"motion-server": server_help, "motion-train": train_help}

    # Without a command, a container runs the image's ENTRYPOINT.
    with open(os.path.join(SOURCE_DIR, "deploy", "Containerfile")) as f:
        entrypoint = json.loads(re.search(r"^ENTRYPOINT (\[.*\])$", f.read(), re.M).group(1))
    claims = set(by_kind.get("PersistentVolumeClaim", {}))
    for kind in ("Deployment", "Job"):
        for o in by_kind.get(kind, {}).values():
            pod = o["spec"]["template"]
            volumes = {v["name"]: v for v in pod["spec"].get("volumes", [])}
            for v in volumes.values():
                claim = v.get("persistentVolumeClaim", {}).get("claimName")
                if claim and claim not in claims:
                    errors.append(f"{o['_where']}: volume {v['name']} claims {claim}, "
                                  "which no manifest defines")
            for c in pod["spec"]["containers"]:
                program = (c.get("command") or entrypoint)[0]
                if program not in helps:
                    errors.append(f"{o['_where']}: container {c['name']} runs {program}, "
                                  "not a program we build")
                    continue
                for a in c.get("args", []):
                    if a.startswith("--") and not re.search(rf"(^|[\s,]){re.escape(a)}(?=[\s=]|$)",
                                                            helps[program], re.M):
                        errors.append(f"{o['_where']}: {program} has no flag {a}")
                for m in c.get("volumeMounts", []):
                    if m["name"] not in volumes:
                        errors.append(f"{o['_where']}: mount {m['name']} has no volume")

    deployment = by_kind["Deployment"]["motion-server"]
    pod = deployment["spec"]["template"]
    labels = pod["metadata"].get("labels", {})
    container = next(c for c in pod["spec"]["containers"] if c["name"] == "motion-server")
    args = container["args"]
    ports = {p["name"]: p["containerPort"] for p in container["ports"]}
    if not deployment["spec"]["selector"]["matchLabels"].items() <= labels.items():
        errors.append("Deployment motion-server: selector does not match its pod labels")
    for name, port in (("--listen", "grpc"), ("--metrics", "metrics")):
        value = flag(args, name)
        if value is None or port_of(value) != ports.get(port):
            errors.append(f"motion-server {name} {value} is not on containerPort {port} ({ports.get(port)})")
    if container["readinessProbe"]["grpc"]["port"] != ports.get("grpc"):
        errors.append("the readiness probe does not ask the gRPC port")
    annotations = pod["metadata"].get("annotations", {})
    if annotations.get("prometheus.io/scrape") != "true" or \
            int(annotations.get("prometheus.io/port", 0)) != ports.get("metrics"):
        errors.append("prometheus.io annotations do not point at the metrics port "
                      "(deploy/prometheus-k8s.yml keeps pods by them)")
    if labels.get("app") != "motion-server":
        errors.append("pods lack app=motion-server, which deploy/prometheus-k8s.yml keeps")
    grace = pod["spec"].get("terminationGracePeriodSeconds", 30)
    if not grace > float(flag(args, "--shutdown-deadline") or 10):
        errors.append(f"terminationGracePeriodSeconds {grace} does not outlast --shutdown-deadline")

    for s in by_kind.get("Service", {}).values():
        if not s["spec"]["selector"].items() <= labels.items():
            errors.append(f"{s['_where']}: selector {s['spec']['selector']} matches no motion-server pod")
        for p in s["spec"]["ports"]:
            if isinstance(p["targetPort"], str) and p["targetPort"] not in ports:
                errors.append(f"{s['_where']}: targetPort {p['targetPort']} is no container port")

    hpa_metrics = []
    for hpa in by_kind.get("HorizontalPodAutoscaler", {}).values():
        ref = hpa["spec"]["scaleTargetRef"]
        if by_kind.get(ref["kind"], {}).get(ref["name"]) is None:
            errors.append(f"{hpa['_where']}: scales {ref['kind']} {ref['name']}, which does not exist")
        hpa_metrics += [m["pods"]["metric"]["name"] for m in hpa["spec"]["metrics"] if m["type"] == "Pods"]
    with Harness("k8s") as h:
        exported = h.metrics(h.start_server())
    for name in hpa_metrics:
        if not re.search(rf"^{re.escape(name)}[ {{]", exported, re.M):
            errors.append(f"the HPA scales on {name}, which motion-server does not export")

    assert not errors, "deploy/k8s:\n" + "\n".join(errors)
    print(f"{len(objects)} objects in deploy/k8s: fields and cross-references check out")


if __name__ == "__main__":
    main()
