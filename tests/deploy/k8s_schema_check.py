#!/usr/bin/python3
"""Strict offline checker for Kubernetes manifests (no cluster, no network).

Usage: /usr/bin/python3 tests/deploy/k8s_schema_check.py [--external KIND/NAME]... PATH...
(PATH: a file, a folder of *.yaml / *.yml, or - for standard input, e.g. the output of
`kubectl kustomize`; --external names an object made outside the manifests, such as the
Secret of CURVE keys that `kubectl create secret` makes, which pods may refer to)

Walks every document with the model classes of Debian's python3-kubernetes (API ~1.22):
each object's fields are looked up in the class's `openapi_types` / `attribute_map`, so it
reports unknown fields (typos), wrong types, missing required fields and unknown
apiVersion/kind pairs. Then it checks what a schema cannot: duplicate YAML keys, a name on
every object, a Deployment's selector matching its pod labels, every Service selecting some
pods, and every ConfigMap, Secret and PersistentVolumeClaim a pod refers to being among the
checked objects. A folder's kustomization.yaml must list existing files, and every manifest
in the folder. Exit status: 0 all valid, 1 problems found, 2 bad usage.

Only /usr/bin/python3 sees Debian's python3-kubernetes and python3-yaml.
"""

import datetime
import glob
import inspect
import os
import re
import sys

try:
    import yaml
    import kubernetes.client as k8s
    import kubernetes.client.api as k8s_api
except ImportError as error:
    sys.exit(f"k8s_schema_check: needs python3-kubernetes and python3-yaml under "
             f"/usr/bin/python3 ({error}); apt-get install python3-kubernetes")

PRIMITIVES = {"str", "int", "float", "bool", "object", "datetime", "date"}
# Resource quantities are strings in the model but the API also takes numbers ("cpu: 1").
QUANTITY_FIELDS = {("V1ResourceRequirements", "limits"), ("V1ResourceRequirements", "requests"),
                   ("V1PersistentVolumeSpec", "capacity")}
KUSTOMIZATION_KEYS = {
    "apiVersion", "kind", "namespace", "namePrefix", "nameSuffix", "resources", "components",
    "images", "labels", "commonLabels", "commonAnnotations", "configMapGenerator",
    "secretGenerator", "generatorOptions", "patches", "patchesStrategicMerge",
    "patchesJson6902", "replicas", "replacements", "vars", "crds", "openapi", "buildMetadata",
    "transformers", "generators", "validators", "helmCharts", "sortOptions"}


class UniqueKeyLoader(yaml.SafeLoader):
    """A YAML loader that refuses a key given twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def known_kinds():
    """(apiVersion, kind) -> model class name, read from the client's create calls."""
    kinds = {}
    call = re.compile(r"call_api\(\s*'(/apis?/[^']*)',\s*'POST'.*?response_type='(\w+)'",
                      re.S)
    # The modules' text, not inspect.getsource: tokenizing every class takes seconds.
    for module in glob.glob(os.path.join(os.path.dirname(k8s_api.__file__), "*_api.py")):
        with open(module, encoding="utf-8") as source:
            text = source.read()
        for path, model in call.findall(text):
            parts = path.strip("/").split("/")
            api_version = parts[1] if parts[0] == "api" else f"{parts[1]}/{parts[2]}"
            # V1Deployment, V2beta2HorizontalPodAutoscaler, CoreV1Event -> the kind.
            kind = re.sub(r"^(?:[A-Z][a-z]+)*V\d+(?:(?:alpha|beta)\d+)?(?=[A-Z])", "", model)
            if kind != "Status" and hasattr(k8s, model):
                kinds[(api_version, kind)] = model
    return kinds


def required_fields(model_class):
    """Attributes whose setter refuses None: the schema's required fields."""
    required = set()
    for attribute in model_class.openapi_types:
        setter = getattr(model_class, attribute).fset
        if setter is not None and "must not be `None`" in inspect.getsource(setter):
            required.add(attribute)
    return required


def type_name(value):
    return type(value).__name__


def check_value(value, type_spec, where, problems, quantity=False):
    """Checks one value against a client type string: 'int', 'list[V1Container]', ..."""
    if type_spec.startswith("list["):
        if not isinstance(value, list):
            problems.append(f"{where}: expected a list, got {type_name(value)} {value!r}")
            return
        for index, item in enumerate(value):
            check_value(item, type_spec[5:-1], f"{where}[{index}]", problems, quantity)
        return
    if type_spec.startswith("dict("):
        if not isinstance(value, dict):
            problems.append(f"{where}: expected a mapping, got {type_name(value)} {value!r}")
            return
        item_type = type_spec[type_spec.index(",") + 1:-1].strip()
        for key, item in value.items():
            if not isinstance(key, str):
                problems.append(f"{where}: key {key!r} must be a string")
            check_value(item, item_type, f"{where}.{key}", problems, quantity)
        return
    if type_spec in PRIMITIVES:
        is_bool = isinstance(value, bool)
        ok = {
            "str": isinstance(value, str) or
                   (quantity and isinstance(value, (int, float)) and not is_bool),
            "int": isinstance(value, int) and not is_bool,
            "float": isinstance(value, (int, float)) and not is_bool,
            "bool": is_bool,
            "object": True,  # int-or-string and free-form fields
            "datetime": isinstance(value, (str, datetime.datetime)),
            "date": isinstance(value, (str, datetime.date)),
        }[type_spec]
        if not ok:
            problems.append(f"{where}: expected {type_spec}, got {type_name(value)} {value!r}")
        return
    check_model(value, type_spec, where, problems)


def check_model(value, model_name, where, problems):
    model_class = getattr(k8s, model_name, None)
    if model_class is None:
        problems.append(f"{where}: the client has no model {model_name}")
        return
    if not isinstance(value, dict):
        problems.append(f"{where}: expected a {model_name} mapping, got {type_name(value)}")
        return
    by_json_name = {json: attr for attr, json in model_class.attribute_map.items()}
    for key, item in value.items():
        if key not in by_json_name:
            problems.append(f"{where}.{key}: unknown field for {model_name}")
            continue
        attribute = by_json_name[key]
        if item is None:
            continue  # an explicit null means "not set" to the API server
        check_value(item, model_class.openapi_types[attribute], f"{where}.{key}", problems,
                    (model_name, attribute) in QUANTITY_FIELDS)
    for attribute in sorted(required_fields(model_class)):
        if value.get(model_class.attribute_map[attribute]) is None:
            problems.append(f"{where}.{model_class.attribute_map[attribute]}: "
                            f"required field missing for {model_name}")


def pod_template(document):
    kind = document.get("kind")
    spec = document.get("spec") or {}
    if kind == "Pod":
        return document
    if kind == "CronJob":
        return ((spec.get("jobTemplate") or {}).get("spec") or {}).get("template")
    if kind in {"Deployment", "StatefulSet", "DaemonSet", "ReplicaSet", "Job"}:
        return spec.get("template")
    return None


def references(pod_spec):
    """(kind, name) of the ConfigMaps, Secrets and claims a pod spec uses."""
    refs = []
    for volume in pod_spec.get("volumes") or []:
        if "configMap" in volume:
            refs.append(("ConfigMap", volume["configMap"].get("name")))
        if "secret" in volume:
            refs.append(("Secret", volume["secret"].get("secretName")))
        if "persistentVolumeClaim" in volume:
            refs.append(("PersistentVolumeClaim",
                         volume["persistentVolumeClaim"].get("claimName")))
    for container in (pod_spec.get("containers") or []) + (pod_spec.get("initContainers") or []):
        for source in container.get("envFrom") or []:
            for field, kind in (("configMapRef", "ConfigMap"), ("secretRef", "Secret")):
                if field in source and not source[field].get("optional"):
                    refs.append((kind, source[field].get("name")))
        for variable in container.get("env") or []:
            value_from = variable.get("valueFrom") or {}
            for field, kind in (("configMapKeyRef", "ConfigMap"), ("secretKeyRef", "Secret")):
                if field in value_from and not value_from[field].get("optional"):
                    refs.append((kind, value_from[field].get("name")))
    return refs


def cross_check(objects, external=()):
    """Checks between objects; `objects` is a list of (label, document) of valid objects,
    `external` the (kind, name) made outside them, which any namespace may refer to."""
    problems = []
    present = {(doc["kind"], (doc.get("metadata") or {}).get("namespace"),
                doc["metadata"]["name"]) for _, doc in objects}
    pod_labels = []  # (namespace, labels) of every pod template
    for label, doc in objects:
        namespace = doc["metadata"].get("namespace")
        template = pod_template(doc)
        if template is None:
            continue
        labels = (template.get("metadata") or {}).get("labels") or {}
        pod_labels.append((namespace, labels))
        selector = (doc.get("spec") or {}).get("selector")
        if doc["kind"] in {"Deployment", "StatefulSet", "DaemonSet", "ReplicaSet"}:
            wanted = (selector or {}).get("matchLabels") or {}
            if not wanted or any(labels.get(k) != v for k, v in wanted.items()):
                problems.append(f"{label}: .spec.selector.matchLabels {wanted} does not "
                                f"select the pod template's labels {labels}")
        for kind, name in references(template.get("spec") or {}):
            if (kind, namespace, name) not in present and (kind, name) not in external:
                problems.append(f"{label}: refers to {kind} {name!r}, which is not among "
                                f"the checked objects")
    for label, doc in objects:
        if doc["kind"] != "Service":
            continue
        selector = (doc.get("spec") or {}).get("selector")
        namespace = doc["metadata"].get("namespace")
        if selector and not any(
                ns == namespace and all(labels.get(k) == v for k, v in selector.items())
                for ns, labels in pod_labels):
            problems.append(f"{label}: .spec.selector {selector} selects no pod template")
    return problems


def check_kustomization(path, document):
    problems = []
    for key in document:
        if key not in KUSTOMIZATION_KEYS:
            problems.append(f"{path}: unknown kustomization field {key!r}")
    folder = os.path.dirname(path)
    listed = set()
    for resource in document.get("resources") or []:
        target = os.path.normpath(os.path.join(folder, resource))
        listed.add(target)
        if not os.path.exists(target):
            problems.append(f"{path}: resource {resource!r} does not exist")
    for manifest in manifests_in(folder):
        if os.path.normpath(manifest) not in listed:
            problems.append(f"{path}: {os.path.basename(manifest)} is not in its resources, "
                            f"so `kubectl apply -k` would skip it")
    return problems


def manifests_in(folder):
    files = glob.glob(os.path.join(folder, "*.yaml")) + glob.glob(os.path.join(folder, "*.yml"))
    return sorted(f for f in files
                  if os.path.basename(f) not in {"kustomization.yaml", "kustomization.yml"})


def expand(paths):
    files = []
    for path in paths:
        if os.path.isdir(path):
            found = manifests_in(path)
            for name in ("kustomization.yaml", "kustomization.yml"):
                if os.path.exists(os.path.join(path, name)):
                    found.append(os.path.join(path, name))
            if not found:
                sys.exit(f"k8s_schema_check: no *.yaml or *.yml in {path}")
            files += found
        elif path == "-" or os.path.isfile(path):
            files.append(path)
        else:
            print(f"k8s_schema_check: no such file or folder: {path}", file=sys.stderr)
            sys.exit(2)
    return files


def main(argv):
    if len(argv) < 2 or argv[1] in {"-h", "--help"}:
        print(__doc__.strip(), file=sys.stderr)
        return 2 if len(argv) < 2 else 0
    external, paths, args = set(), [], argv[1:]
    while args:
        if args[0] == "--external":
            if len(args) < 2 or "/" not in args[1]:
                print("--external: required KIND/NAME, e.g. Secret/taxirl-keys", file=sys.stderr)
                return 2
            kind, name = args[1].split("/", 1)
            external.add((kind, name))
            args = args[2:]
        else:
            paths.append(args[0])
            args = args[1:]
    if not paths:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    kinds = known_kinds()
    passed, failed, objects, cross_problems = 0, 0, [], []
    for path in expand(paths):
        try:
            text = sys.stdin.read() if path == "-" else open(path, encoding="utf-8").read()
            documents = list(yaml.load_all(text, Loader=UniqueKeyLoader))
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
            print(f"{path}: INVALID\n    cannot read YAML: {error}")
            failed += 1
            continue
        for index, document in enumerate(documents):
            label = f"{path}[{index}]"
            if document is None:
                continue
            if not isinstance(document, dict):
                print(f"{label}: INVALID\n    expected an object mapping, got "
                      f"{type_name(document)}")
                failed += 1
                continue
            api_version, kind = document.get("apiVersion"), document.get("kind")
            if kind == "Kustomization":
                problems = check_kustomization(path, document)
            elif (api_version, kind) not in kinds:
                problems = [f"unknown apiVersion/kind {api_version}/{kind}"]
            else:
                problems = []
                check_model(document, kinds[(api_version, kind)], "", problems)
                if not (document.get("metadata") or {}).get("name"):
                    problems.append(".metadata.name: every object needs a name")
            name = (document.get("metadata") or {}).get("name", "-")
            label = f"{label} {kind}/{name}"
            if problems:
                print(f"{label}: INVALID")
                for problem in problems:
                    print(f"    {problem}")
                failed += 1
            else:
                print(f"{label}: ok")
                passed += 1
                if kind != "Kustomization":
                    objects.append((label, document))
    cross_problems = cross_check(objects, external)
    for problem in cross_problems:
        print(f"{problem}")
    print(f"{passed} passed, {failed} failed, {len(cross_problems)} cross-object problems")
    return 1 if failed or cross_problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
