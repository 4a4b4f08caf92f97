#!/usr/bin/env python3
"""Checks of the Kubernetes manifests in deploy/k8s/ (run by deploy/k8s/ci-test.sh).

1. Schema: every resource validates, strictly (no unknown fields), against the Kubernetes
   OpenAPI schemas that the PyPI package kubernetes-validate ships (offline), for the oldest
   version the design needs (1.29: backoffLimitPerIndex on by default), 1.33 (where it is GA)
   and the package's newest.
2. Design: the fields the farm design relies on (docs/distributed.md) -- an Indexed Job whose
   completions equal its SHARDS, retried per index with restartPolicy Never, a merge Job that
   agrees on SHARDS, OUT, image and volume, both mounting the one ReadWriteMany claim at DATA.
   Each rule is also shown to catch a manifest broken on purpose.
3. Execution (with --luch BIN): the containers' own commands, run here with /bin/sh as the pods
   would run them (JOB_COMPLETION_INDEX = 0..N-1 in a shuffled order, DATA = a temporary
   directory, a small image), then the merge Job's command; the merged EXR must be byte-identical
   to the one-process `luch render --spp SPP` but for the render time (deploy/image_cmp.py); a
   shard pod run again leaves its existing part alone; a merge with a part missing must fail
   naming the shard.

    python3 deploy/k8s/check_manifests.py [--luch target/release/luch]

Prints one line per check and 'k8s manifests: N passed, N failed'; exits 1 if any failed.
"""

import argparse
import copy
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import traceback
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import image_cmp  # noqa: E402  (deploy/image_cmp.py: the bytes but for the render time)

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
MANIFESTS = ["pvc.yaml", "shards-job.yaml", "merge-job.yaml"]
# Oldest version with backoffLimitPerIndex on by default (beta), the version
# where they are GA, and whatever newest the installed kubernetes-validate knows.
SCHEMA_VERSIONS = ["1.29.0", "1.33.0", "latest"]


def load():
    """{file name: resource} for the three manifests (one resource per file)."""
    out = {}
    for name in MANIFESTS:
        docs = [d for d in yaml.safe_load_all((HERE / name).read_text()) if d is not None]
        if len(docs) != 1:
            raise ValueError(f"deploy/k8s/{name}: expected one resource, found {len(docs)}")
        out[name] = docs[0]
    return out


def env_of(container):
    """The container's plain env values (valueFrom entries map to None)."""
    return {e["name"]: e.get("value") for e in container.get("env", [])}


def env_from_of(container):
    return {e["name"]: e["valueFrom"] for e in container.get("env", []) if "valueFrom" in e}


def pod_spec(job):
    return job["spec"]["template"]["spec"]


def only_container(job, where, problems):
    cs = pod_spec(job).get("containers", [])
    if len(cs) != 1:
        problems.append(f"{where}: expected one container, found {len(cs)}")
        return None
    return cs[0]


def claim_mount(job, container, where, problems):
    """(claimName, mountPath) of the container's PVC-backed volume."""
    vols = {v["name"]: v for v in pod_spec(job).get("volumes", [])}
    found = []
    for m in container.get("volumeMounts", []):
        v = vols.get(m["name"])
        if v is None:
            problems.append(f"{where}: volumeMount '{m['name']}' names no volume")
        elif "persistentVolumeClaim" in v:
            found.append((v["persistentVolumeClaim"]["claimName"], m["mountPath"]))
    if len(found) != 1:
        problems.append(f"{where}: expected one PersistentVolumeClaim mount, found {len(found)}")
        return None, None
    return found[0]


def int_env(env, key, where, problems):
    v = env.get(key)
    try:
        n = int(v)
        if n < 1:
            raise ValueError
        return n
    except (TypeError, ValueError):
        problems.append(f"{where}: env {key} must be a positive integer string, not {v!r}")
        return None


def design_problems(res):
    """Every way the manifests break the design, as messages (empty: none)."""
    p = []
    pvc, shards, merge = res["pvc.yaml"], res["shards-job.yaml"], res["merge-job.yaml"]

    if pvc.get("kind") != "PersistentVolumeClaim":
        p.append("pvc.yaml: kind must be PersistentVolumeClaim")
    if "ReadWriteMany" not in pvc.get("spec", {}).get("accessModes", []):
        p.append("pvc.yaml: accessModes must include ReadWriteMany (shard pods run on many nodes)")

    for name, job in (("shards-job.yaml", shards), ("merge-job.yaml", merge)):
        if job.get("kind") != "Job" or job.get("apiVersion") != "batch/v1":
            p.append(f"{name}: must be a batch/v1 Job")
        if pod_spec(job).get("restartPolicy") != "Never":
            p.append(f"{name}: restartPolicy must be Never (a retry is a new pod; required by backoffLimitPerIndex)")

    s = shards["spec"]
    where = "shards-job.yaml"
    if s.get("completionMode") != "Indexed":
        p.append(f"{where}: completionMode must be Indexed (JOB_COMPLETION_INDEX is the shard)")
    if not isinstance(s.get("backoffLimitPerIndex"), int) or s["backoffLimitPerIndex"] < 1:
        p.append(f"{where}: backoffLimitPerIndex must be >= 1 (a failed shard is retried alone)")
    mfi = s.get("maxFailedIndexes")
    if mfi is not None and isinstance(s.get("completions"), int) and mfi < s["completions"]:
        p.append(f"{where}: maxFailedIndexes ({mfi}) would fail the Job, and stop the shards still "
                 "running, when one shard fails for good: leave it out")
    sc = only_container(shards, where, p)
    mc = only_container(merge, "merge-job.yaml", p)
    if sc is None or mc is None:
        return p
    se, me = env_of(sc), env_of(mc)
    n = int_env(se, "SHARDS", where, p)
    int_env(se, "SPP", where, p)
    if n is not None:
        if s.get("completions") != n:
            p.append(f"{where}: completions ({s.get('completions')}) must equal env SHARDS ({n})")
        par = s.get("parallelism", 1)
        if not isinstance(par, int) or not 1 <= par <= n:
            p.append(f"{where}: parallelism ({par}) must be in 1..completions ({n})")
        if int_env(me, "SHARDS", "merge-job.yaml", p) not in (None, n):
            p.append(f"merge-job.yaml: env SHARDS ({me.get('SHARDS')}) must equal shards-job.yaml's ({n})")
    script = " ".join(sc.get("command", []) + sc.get("args", []))
    if "$JOB_COMPLETION_INDEX" not in script:
        p.append(f"{where}: the command must read $JOB_COMPLETION_INDEX")
    for flag in ("--shard", "--spp", "--out", "--threads"):
        if flag not in script:
            p.append(f"{where}: the command must pass {flag} to luch render")
    tf = env_from_of(sc).get("THREADS", {}).get("resourceFieldRef", {})
    if tf.get("resource") != "limits.cpu" or tf.get("containerName") != sc.get("name"):
        p.append(f"{where}: env THREADS must come from this container's limits.cpu (resourceFieldRef)")
    if "cpu" not in sc.get("resources", {}).get("limits", {}):
        p.append(f"{where}: the container needs a cpu limit (it sets luch --threads)")
    if merge["spec"].get("completionMode", "NonIndexed") != "NonIndexed" or merge["spec"].get("completions", 1) != 1:
        p.append("merge-job.yaml: the merge is one pod (NonIndexed, completions 1)")
    mscript = " ".join(mc.get("command", []) + mc.get("args", []))
    if " merge " not in mscript:
        p.append("merge-job.yaml: the command must run luch merge")

    for key in ("OUT", "DATA", "LUCH"):
        if se.get(key) != me.get(key):
            p.append(f"env {key} differs: shards-job.yaml {se.get(key)!r}, merge-job.yaml {me.get(key)!r}")
    if sc.get("image") != mc.get("image"):
        p.append(f"image differs: shards-job.yaml {sc.get('image')!r}, merge-job.yaml {mc.get('image')!r}")
    claim = pvc.get("metadata", {}).get("name")
    for name, job, c, e in (("shards-job.yaml", shards, sc, se), ("merge-job.yaml", merge, mc, me)):
        cn, mp = claim_mount(job, c, name, p)
        if cn is not None and cn != claim:
            p.append(f"{name}: claimName {cn!r} is not pvc.yaml's {claim!r}")
        if mp is not None and mp != e.get("DATA"):
            p.append(f"{name}: the claim is mounted at {mp!r}, but env DATA is {e.get('DATA')!r}")
    return p


def schema_problems(res, versions):
    import kubernetes_validate

    p = []
    for name, r in res.items():
        for v in versions:
            v = kubernetes_validate.latest_version() if v == "latest" else v
            try:
                kubernetes_validate.validate(r, v, strict=True)
            except Exception as e:  # ValidationError, SchemaNotFoundError, ...
                p.append(f"{name} against Kubernetes {v}: {getattr(e, 'message', e)}")
    return p


# Manifests broken on purpose, and a word each that the design check must then say.
def _set(path, value):
    def f(res):
        node = res
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return f


def _del(path):
    def f(res):
        node = res
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]

    return f


def _env(file, key, value):
    def f(res):
        for e in pod_spec(res[file])["containers"][0]["env"]:
            if e["name"] == key:
                e["value"] = value

    return f


def _script(file, old, new):
    def f(res):
        c = pod_spec(res[file])["containers"][0]
        c["command"] = [s.replace(old, new) for s in c["command"]]

    return f


SJ, MJ = "shards-job.yaml", "merge-job.yaml"
MUTATIONS = [
    ("completions != SHARDS", _set([SJ, "spec", "completions"], 5), "completions (5) must equal env SHARDS (4)"),
    ("NonIndexed shards", _set([SJ, "spec", "completionMode"], "NonIndexed"), "completionMode must be Indexed"),
    ("no per-index retries", _del([SJ, "spec", "backoffLimitPerIndex"]), "backoffLimitPerIndex"),
    ("OnFailure restarts", _set([SJ, "spec", "template", "spec", "restartPolicy"], "OnFailure"), "restartPolicy must be Never"),
    ("merge SHARDS differs", _env(MJ, "SHARDS", "8"), "merge-job.yaml: env SHARDS (8)"),
    ("merge OUT differs", _env(MJ, "OUT", "renders/other"), "env OUT differs"),
    ("claim name differs", _set([MJ, "spec", "template", "spec", "volumes", 0, "persistentVolumeClaim", "claimName"], "x"), "claimName 'x'"),
    ("mount != DATA", _env(SJ, "DATA", "/mnt"), "mounted at '/data', but env DATA is '/mnt'"),
    ("ReadWriteOnce", _set(["pvc.yaml", "spec", "accessModes"], ["ReadWriteOnce"]), "ReadWriteMany"),
    ("index not read", _script(SJ, "$JOB_COMPLETION_INDEX", "0"), "must read $JOB_COMPLETION_INDEX"),
    ("parallelism > completions", _set([SJ, "spec", "parallelism"], 9), "parallelism (9)"),
    ("maxFailedIndexes 0", _set([SJ, "spec", "maxFailedIndexes"], 0), "maxFailedIndexes (0)"),
]


def cpu_limit_threads(container):
    """What resourceFieldRef limits.cpu with divisor 1 gives: the limit in cores, rounded up."""
    v = str(container["resources"]["limits"]["cpu"])
    cores = int(v[:-1]) / 1000 if v.endswith("m") else float(v)
    return str(max(1, math.ceil(cores)))


def run_container(container, env, cwd):
    cmd = container["command"] + container.get("args", [])
    return subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=600)


def execution_check(res, luch, report):
    shards, merge = res[SJ], res[MJ]
    sc, mc = pod_spec(shards)["containers"][0], pod_spec(merge)["containers"][0]
    se, me = env_of(sc), env_of(mc)
    n = int(se["SHARDS"])
    spp = 16
    size = ["--width", "128", "--height", "128"]
    with tempfile.TemporaryDirectory(prefix="luch-k8s-check.") as tmp:
        data = Path(tmp) / "data"
        (data / Path(se["SCENE"]).parent).mkdir(parents=True)
        shutil.copy(REPO / se["SCENE"], data / se["SCENE"])
        base = {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}
        over = {"DATA": str(data), "LUCH": str(luch), "SPP": str(spp), "LUCH_ARGS": " ".join(size)}
        order = list(range(n))
        random.Random(20).shuffle(order)
        for i in order:
            env = {**base, **{k: v for k, v in se.items() if v is not None}, **over}
            env["THREADS"] = cpu_limit_threads(sc)
            env["JOB_COMPLETION_INDEX"] = str(i)
            r = run_container(sc, env, tmp)
            if r.returncode != 0:
                report(False, f"shard pod {i} exited {r.returncode}: {r.stderr.strip()[-800:]}")
                return
        menv = {**base, **{k: v for k, v in me.items() if v is not None}, "DATA": str(data), "LUCH": str(luch)}
        r = run_container(mc, menv, tmp)
        if r.returncode != 0:
            report(False, f"merge pod exited {r.returncode}: {r.stderr.strip()[-800:]}")
            return
        image = data / me["OUT"] / me["IMAGE"]
        ref = Path(tmp) / "reference.exr"
        one = subprocess.run([str(luch), "render", str(data / se["SCENE"]), "--spp", str(spp), *size,
                              "--quiet", "--out", str(ref)], capture_output=True, text=True, timeout=600)
        if one.returncode != 0:
            report(False, f"one-process render exited {one.returncode}: {one.stderr.strip()[-800:]}")
            return
        same = image_cmp.untimed(image.read_bytes(), str(image)) == image_cmp.untimed(ref.read_bytes(), str(ref))
        report(same, f"the pods' commands (shards {order}, then merge) give an EXR byte-identical to "
                     f"`luch render --spp {spp}` but for renderSeconds ({image.stat().st_size} bytes)" if same else
                     f"{image} differs from the one-process {ref}")
        # A shard pod whose part exists (a re-applied Job) skips it and leaves it as it is.
        part1 = data / me["OUT"] / "parts" / f"part-00001-of-{n:05d}.lpart"
        before = (part1.stat().st_mtime_ns, part1.read_bytes())
        env = {**base, **{k: v for k, v in se.items() if v is not None}, **over}
        env["THREADS"] = cpu_limit_threads(sc)
        env["JOB_COMPLETION_INDEX"] = "1"
        r = run_container(sc, env, tmp)
        report(r.returncode == 0 and "skipped" in r.stdout and (part1.stat().st_mtime_ns, part1.read_bytes()) == before,
               f"a re-run shard pod whose part exists skips it (exit {r.returncode}: {r.stdout.strip()})")
        # A merge with shard 2's part gone fails and names the shard.
        part = data / me["OUT"] / "parts" / f"part-00002-of-{n:05d}.lpart"
        part.unlink()
        image.unlink()
        r = run_container(mc, menv, tmp)
        report(r.returncode != 0 and "shards 2 missing" in r.stderr and not image.exists(),
               f"the merge pod with part 2 missing fails naming it (exit {r.returncode}: {r.stderr.strip()})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--luch", help="luch binary: also run the pods' commands here (needs luch merge)")
    args = ap.parse_args()
    results = []

    def report(ok, what):
        results.append(ok)
        print(f"{'ok' if ok else 'FAILED'}: {what}", flush=True)

    def check(what, fn):
        try:
            fn()
        except Exception:
            report(False, f"{what}: {traceback.format_exc()}")

    res = load()

    def schema():
        try:
            import kubernetes_validate  # noqa: F401
        except ImportError:
            report(False, "schema: the Python package kubernetes-validate is not installed "
                          "(deploy/k8s/ci-test.sh installs it from PyPI into a venv)")
            return
        probs = schema_problems(res, SCHEMA_VERSIONS)
        report(not probs, "schema (strict) for Kubernetes " + ", ".join(SCHEMA_VERSIONS) +
               ("" if not probs else ": " + "; ".join(probs)))
        bad = copy.deepcopy(res)
        bad[SJ]["spec"]["completionMod"] = bad[SJ]["spec"].pop("completionMode")
        bad[MJ]["spec"]["completions"] = "one"
        probs = schema_problems({SJ: bad[SJ], MJ: bad[MJ]}, ["latest"])
        report(len(probs) == 2 and "completionMod" in probs[0] and "'one'" in probs[1],
               f"the schema check rejects an unknown field and a mistyped one: {probs}")

    def design():
        probs = design_problems(res)
        report(not probs, "design fields" + ("" if not probs else ": " + "; ".join(probs)))
        for what, mutate, expect in MUTATIONS:
            bad = copy.deepcopy(res)
            mutate(bad)
            probs = design_problems(bad)
            report(any(expect in q for q in probs), f"design check catches '{what}': {probs}")

    check("schema", schema)
    check("design", design)
    if args.luch:
        if subprocess.run([args.luch, "merge", "--help"], capture_output=True).returncode != 0:
            report(False, f"{args.luch} has no 'merge' command: cannot run the pods' commands")
        else:
            check("execution", lambda: execution_check(res, Path(args.luch).resolve(), report))
    passed = sum(results)
    failed = len(results) - passed
    print(f"\nk8s manifests: {passed} passed, {failed} failed")
    return 0 if failed == 0 and passed > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
