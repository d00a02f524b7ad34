#!/usr/bin/python3
"""Checks that deploy/'s files agree with each other and with the image.

There is no Kubernetes cluster or Docker engine here, so this reads what they would read:
every YAML document parses, the StatefulSet's probes, port, volume, user and Secret fit the image
and the Secret, compose's health check is the image's, and the nginx upstreams name the
StatefulSet's replicas. Run by deploy/test-container.sh; exits 1 naming each disagreement.

Usage: check_manifests.py DEPLOY_DIR [IMAGE_CONFIG_JSON]
"""

import json
import pathlib
import re
import sys

import yaml

problems = []


def expect(condition, message):
    if not condition:
        problems.append(message)


def load_all(path):
    with open(path, encoding="utf-8") as file:
        return [doc for doc in yaml.safe_load_all(file) if doc is not None]


deploy = pathlib.Path(sys.argv[1])
image = None
if len(sys.argv) > 2:
    with open(sys.argv[2], encoding="utf-8") as file:
        image = json.load(file)  # the image's config: User, ExposedPorts, Healthcheck

kustomization = load_all(deploy / "k8s" / "kustomization.yaml")[0]
k8s = {}
for resource in kustomization["resources"]:
    for doc in load_all(deploy / "k8s" / resource):
        k8s[(doc["kind"], doc["metadata"]["name"])] = doc

statefulset = k8s.get(("StatefulSet", "pedonav"))
expect(statefulset is not None, "k8s: no StatefulSet pedonav")
if statefulset:
    spec = statefulset["spec"]
    pod = spec["template"]["spec"]
    container = pod["containers"][0]
    labels = spec["template"]["metadata"]["labels"]
    expect(spec["selector"]["matchLabels"].items() <= labels.items(),
           "StatefulSet: the selector does not match the pod labels")

    headless = k8s.get(("Service", spec["serviceName"]))
    expect(headless is not None and headless["spec"].get("clusterIP") == "None",
           f"StatefulSet: serviceName {spec['serviceName']} is not a headless Service")
    for (kind, name), doc in k8s.items():
        if kind == "Service":
            expect(doc["spec"]["selector"].items() <= labels.items(),
                   f"Service {name}: its selector does not match the pods")
            for port in doc["spec"]["ports"]:
                expect(port["targetPort"] in [p["name"] for p in container["ports"]],
                       f"Service {name}: targetPort {port['targetPort']} is no container port")

    ports = {p["name"]: p["containerPort"] for p in container["ports"]}
    probes = {kind: container.get(kind, {}).get("httpGet", {}) for kind in
              ("startupProbe", "livenessProbe", "readinessProbe")}
    expect(probes["livenessProbe"].get("path") == "/livez", "liveness probe: not /livez")
    expect(probes["readinessProbe"].get("path") == "/readyz", "readiness probe: not /readyz")
    for kind, probe in probes.items():
        expect(probe.get("port") in ports, f"{kind}: port {probe.get('port')} is not declared")
    expect("requests" in container.get("resources", {}), "container: no resource requests")

    mounts = {m["name"]: m["mountPath"] for m in container["volumeMounts"]}
    claims = [c["metadata"]["name"] for c in spec.get("volumeClaimTemplates", [])]
    expect(mounts.get(claims[0] if claims else None) == "/data",
           "StatefulSet: no volume claim template mounted at /data")

    env = {e["name"]: e.get("value") for e in container.get("env", [])}
    keys_file = env.get("PEDONAV_API_KEYS_FILE", "")
    secret_volume = next((v for v in pod["volumes"] if "secret" in v), None)
    expect(secret_volume is not None, "StatefulSet: no Secret volume for the API keys")
    if secret_volume:
        secret = k8s.get(("Secret", secret_volume["secret"]["secretName"]))
        expect(secret is not None,
               f"StatefulSet: Secret {secret_volume['secret']['secretName']} is not defined")
        mount = mounts.get(secret_volume["name"], "")
        key = keys_file.removeprefix(mount + "/") if mount else None
        expect(secret is not None and key in secret.get("stringData", {}),
               f"PEDONAV_API_KEYS_FILE={keys_file} is no key of the Secret mounted at {mount}")

    if image:
        uid = int(image["User"].split(":")[0])
        expect(pod["securityContext"].get("runAsUser") == uid,
               f"StatefulSet: runAsUser is not the image's user {uid}")
        exposed = {int(p.split("/")[0]) for p in image["ExposedPorts"]}
        expect(set(ports.values()) <= exposed, f"StatefulSet: ports {ports} not exposed {exposed}")

    # The proxy's upstreams are exactly the replicas' stable names.
    conf = (deploy / "nginx" / "pedonav.conf").read_text(encoding="utf-8")
    block = re.search(r"^upstream pedonav \{(.*?)^\}", conf, re.MULTILINE | re.DOTALL)
    upstreams = re.findall(r"^\s*server\s+([^\s;]+)", block.group(1) if block else "",
                           re.MULTILINE)
    wanted = [f"{statefulset['metadata']['name']}-{i}.{spec['serviceName']}:{ports['http']}"
              for i in range(spec["replicas"])]
    expect(upstreams == wanted, f"nginx upstreams {upstreams}, expected the replicas {wanted}")

compose = load_all(deploy / "compose.yaml")[0]
service = compose["services"]["pedonav"]
expect(any(v.split(":")[1] == "/data" for v in service["volumes"]),
       "compose: no volume at /data")
keys_file = service["environment"].get("PEDONAV_API_KEYS_FILE", "")
expect(keys_file in [f"/run/secrets/{s}" for s in service.get("secrets", [])],
       f"compose: PEDONAV_API_KEYS_FILE={keys_file} is not one of its secrets")
if image:
    expect(service["healthcheck"]["test"] == image["Healthcheck"]["Test"],
           f"compose: health check {service['healthcheck']['test']} is not the image's "
           f"{image['Healthcheck']['Test']}")
    expect(any(p.split(":")[-1] == "8080" for p in service["ports"]) and
           "8080/tcp" in image["ExposedPorts"], "compose: the published port is not the image's")

for problem in problems:
    print(f"check_manifests: {problem}", file=sys.stderr)
sys.exit(1 if problems else 0)
