"""Validate real /stats and /results answers against the served OpenAPI document.

Starts its own token-less server (SERVER_BINARY, argv[1]) on loopback over a throwaway
database, stores three results through the worker API (one with null E and nu, crack states
with one null state, mode mixity deciles), and checks the statistics and every result row
against the document's StatsResponse and ResultRow schemas; a broken copy must fail.
Run by check.sh."""
import json, subprocess, sys, time, urllib.request, tempfile, os, socket
from openapi_schema_validator import OAS31Validator
from referencing import Registry, Resource
binary = sys.argv[1]
s = socket.socket(); s.bind(("127.0.0.1", 0)); port = s.getsockname()[1]; s.close()
d = tempfile.mkdtemp()
p = subprocess.Popen([binary, "--db", f"{d}/x.sqlite", "--listen", f"127.0.0.1:{port}"],
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
base = f"http://127.0.0.1:{port}"
def req(method, path, body=None):
    data = json.dumps(body).encode() if body is not None else None
    r = urllib.request.Request(base + path, data=data, method=method,
                               headers={"content-type": "application/json"})
    with urllib.request.urlopen(r) as resp:
        t = resp.read()
        return json.loads(t) if t else None
try:
    for _ in range(100):
        try:
            urllib.request.urlopen(base + "/healthz"); break
        except Exception:
            time.sleep(0.1)
    doc = req("GET", "/api/v1/openapi.json")
    scene = json.load(open("scenes/ucs-granite.json"))
    req("POST", "/api/v1/sweeps", {"name": "schema", "scene": scene, "realizations": 3, "seed": 7,
        "axes": [{"path": "boundaries.interphase.tensile_strength_mpa", "values": [4.0]}]})
    def state(stress, k):
        return {"time_s": 0.1, "axial_strain": 0.001, "stress_mpa": stress,
                "joints": {"intraphase": {"mode_i": k, "mode_ii": 1, "mixed": 2},
                           "homophase": {"mode_i": 1, "mode_ii": k, "mixed": 0},
                           "interphase": {"mode_i": 0, "mode_ii": 0, "mixed": 3}, "total": 2 * k + 7},
                "kranz": {t: {"cracks": k + i, "length_mm": 0.5 * (k + i)} for i, t in
                          enumerate(["grain_boundary", "intragranular", "intergranular", "transgranular"])}}
    for r in range(3):
        lease = req("POST", "/api/v1/jobs/claim", {"worker": "w"})
        sm = {"version": 1, "test": "ucs" if r else "brazilian", "seed": 7, "realization": lease["scene"]["realization"],
              "grains": 1, "triangles": 1, "cohesive_elements": 1, "nodes": 3, "steps": 1, "time_step_s": 1e-8,
              "wall_s": 1.0, "element_steps_per_s": 1.0, "peak_stress_mpa": 150.0 + r, "strain_at_peak": 0.003,
              "youngs_modulus_gpa": None if r == 0 else 60.0, "poisson_ratio": None if r == 0 else 0.25,
              "crack_initiation_mpa": None, "crack_initiation_lsr_mpa": 50.0, "crack_initiation_count_mpa": 40.0,
              "crack_damage_mpa": 120.0,
              "cracks": {"intraphase": {"mode_i": 1, "mode_ii": 1, "mixed": 1}, "homophase": {"mode_i": 1, "mode_ii": 1, "mixed": 1},
                         "interphase": {"mode_i": 1, "mode_ii": 1, "mixed": 1}, "total": 9},
              "mode_mixity_deciles": [i / 10 for i in range(11)] if r else None,
              "crack_states": {"crack_initiation": None, "crack_damage": state(120.0, r + 1),
                               "peak": state(150.0, r + 2), "stop": state(60.0, r + 3)},
              "energy": {"external_j": 1, "strain_j": 1, "kinetic_j": 0, "damping_j": 0, "fracture_j": 0,
                         "friction_j": 0, "contact_j": 0, "balance_error": 0.001},
              "stopped_because": "post_peak_drop", "scene": {}, "core_version": "x"}
        req("POST", f"/api/v1/jobs/{lease['job']}/result", {"lease_token": lease["lease_token"], "summary": sm})
    stats = req("GET", "/api/v1/sweeps/1/stats")
    rows = req("GET", "/api/v1/sweeps/1/results")
    registry = Registry().with_resource("urn:doc", Resource.opaque(doc))
    def check(name, value, quiet=False):
        schema = {"$ref": f"urn:doc#/components/schemas/{name}"}
        errors = list(OAS31Validator(schema, registry=registry).iter_errors(value))
        for e in ([] if quiet else errors[:5]):
            print(name, "INVALID:", e.message, list(e.path))
        return not errors
    bad = json.loads(json.dumps(stats)); bad["points"][0]["crack_states"]["peak"]["kind_fractions"]["intraphase"]["mean"] = "x"
    assert not check("StatsResponse", bad, quiet=True), "the validator accepts anything"
    ok = check("StatsResponse", stats)
    ok &= all(check("ResultRow", r) for r in rows)
    assert stats["points"][0]["youngs_modulus_gpa"]["n"] == 2
    assert stats["points"][0]["crack_states"]["peak"]["n"] == 3
    assert stats["points"][0]["crack_states"]["crack_initiation"]["n"] == 0
    print("schemas of", list(stats["points"][0]["crack_states"]["peak"].keys()))
    print("valid" if ok else "INVALID")
    sys.exit(0 if ok else 1)
finally:
    p.terminate(); p.wait()
