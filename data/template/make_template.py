#!/usr/bin/env python3
"""Build osteon's generic labelled model ("the template") from the OpenSim meshes.

    python3 data/template/make_template.py            # writes data/template/*, docs/template/*.svg
    python3 data/template/make_template.py --check    # also computes the 13 seed frames, exit 1 on failure
    python3 data/template/make_template.py --src DIR  # the OpenSim meshes (default ../shared/data/opensim)

Pure python 3, standard library only; the output is byte-identical on every run. The placements
and the region rules are data (PLACEMENT and RULES below); docs/template.md explains each one.
Every rule is written for a RIGHT part in that part's own OpenSim source frame (metres; X anterior,
Y superior, Z to the body's right); a left part's regions are the same vertex indices of its mirror.
"""
import json
import math


import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
DEFAULT_SRC = os.path.join(os.path.dirname(ROOT), "shared", "data", "opensim")
COMMIT = "20a888b9655e73fb84963d6e03eee3752cf6074b"

# ---------------------------------------------------------------------------------------------
# Parts: (part, source OBJ, OpenSim .vtp it was converted from, model, mirror of)
PARTS = [
    ("pelvis_r", "pelvis.obj", "pelvis.vtp", "gait2392", None),
    ("pelvis_l", "pelvis.obj", "pelvis.vtp", "gait2392", "pelvis_r"),
    ("sacrum", "sacrum.obj", "sacrum.vtp", "gait2392", None),
    ("lumbar1", "lumbar1.obj", "lumbar1.vtp", "Geometry folder", None),
    ("lumbar2", "lumbar2.obj", "lumbar2.vtp", "Geometry folder", None),
    ("lumbar3", "lumbar3.obj", "lumbar3.vtp", "Geometry folder", None),
    ("lumbar4", "lumbar4.obj", "lumbar4.vtp", "Geometry folder", None),
    ("lumbar5", "lumbar5.obj", "lumbar5.vtp", "Geometry folder", None),
    ("ribcage", "ribcage.obj", "ribcage.vtp", "Geometry folder", None),
    ("clavicle_l", "r_clavicle.obj", "r_clavicle.vtp", "Arm26", "clavicle_r"),
    ("clavicle_r", "r_clavicle.obj", "r_clavicle.vtp", "Arm26", None),
    ("scapula_l", "r_scapula.obj", "r_scapula.vtp", "Arm26", "scapula_r"),
    ("scapula_r", "r_scapula.obj", "r_scapula.vtp", "Arm26", None),
    ("humerus_l", "arm_r_humerus.obj", "arm_r_humerus.vtp", "Arm26", "humerus_r"),
    ("humerus_r", "arm_r_humerus.obj", "arm_r_humerus.vtp", "Arm26", None),
    ("ulna_l", "arm_r_ulna.obj", "arm_r_ulna.vtp", "Arm26", "ulna_r"),
    ("ulna_r", "arm_r_ulna.obj", "arm_r_ulna.vtp", "Arm26", None),
    ("femur_l", "femur_r.obj", "femur_r.vtp", "gait2392", "femur_r"),
    ("femur_r", "femur_r.obj", "femur_r.vtp", "gait2392", None),
    ("tibia_l", "tibia_r.obj", "tibia_r.vtp", "gait2392", "tibia_r"),
    ("tibia_r", "tibia_r.obj", "tibia_r.vtp", "gait2392", None),
]

SKIN = [  # bone -> parts, in the recipe's bone order
    ("hips", ["pelvis_r", "pelvis_l", "sacrum"]),
    ("lower_spine", ["lumbar1", "lumbar2", "lumbar3", "lumbar4", "lumbar5"]),
    ("chest", ["ribcage"]),
    ("shoulder_l", ["clavicle_l", "scapula_l"]), ("shoulder_r", ["clavicle_r", "scapula_r"]),
    ("upper_arm_l", ["humerus_l"]), ("upper_arm_r", ["humerus_r"]),
    ("forearm_l", ["ulna_l"]), ("forearm_r", ["ulna_r"]),
    ("thigh_l", ["femur_l"]), ("thigh_r", ["femur_r"]),
    ("shin_l", ["tibia_l"]), ("shin_r", ["tibia_r"]),
]

I3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]

# ---------------------------------------------------------------------------------------------
# Placement: each part's pose in the pelvis frame of gait2392 (OpenSim axes), as a chain of
# rigid transforms {"R": 3x3, "t": [x, y, z]} applied child first: p_parent = R p + t.
# Then the pelvis frame is lifted by PELVIS_HEIGHT and turned into osteon's world axes.
PELVIS_HEIGHT = 0.95  # m: ankle joint 0.8919 m below the pelvis origin, plus about 6 cm of foot
HIP_R = [-0.0707, -0.0661, 0.0835]        # gait2392 hip_r, pelvis frame
KNEE = [-0.0045, -0.3958, 0.0]            # gait2392 knee_r at knee angle 0, femur frame
LUMBAR_JOINT = [-0.1007, 0.0815, 0.0]     # gait2392 back joint, pelvis frame
SHOULDER = [-0.017545, -0.007, 0.17]      # Arm26 r_shoulder, base (thorax) frame
ELBOW = [0.0061, -0.2904, -0.0123]        # Arm26 r_elbow, humerus frame
# Arm26 attaches ground_r_clavicle.vtp / ground_r_scapula.vtp to its base frame; they are
# r_clavicle.vtp / r_scapula.vtp moved by these rigid transforms (found by ICP on the two files,
# residual below 1e-7 m; the scapula's is exactly Ry(-15 deg) Rz(-10 deg)).
CLAVICLE_IN_BASE = {"R": [[0.9990482333, -0.0000019400, -0.0436191196],
                          [0.0015242540, 0.9993908016, 0.0348669218],
                          [0.0435924792, -0.0349002233, 0.9984396177]],
                    "t": [0.006325, 0.00693, 0.025465]}
SCAPULA_IN_BASE = {"R": [[0.9512512851, 0.1677315135, -0.2588187240],
                         [-0.1736485496, 0.9848076874, 0.0],
                         [0.2548865900, 0.0449439445, 0.9659258263]],
                   "t": [-0.008, 0.027, 0.161]}
# Choices where no model places a part (docs/template.md, "Placement"):
DISC = 0.009            # m, gap between successive lumbar vertebral bodies (and L5 to S1)
BODY_DEPTH = 0.034      # m, a lumbar vertebral body = the front BODY_DEPTH of the vertebra
LORDOSIS_X = {"lumbar5": 0.000, "lumbar4": 0.006, "lumbar3": 0.009, "lumbar2": 0.008,
              "lumbar1": 0.004}  # m, anterior shift of each body centre from L5's (a lordosis)
S1_TOP = [-0.112, 0.080]  # pelvis frame (x, y): the centre of the sacrum's S1 endplate
T12_IN_RIBCAGE = [-0.030, 0.035]  # ribcage frame (x, y): the foot of the (absent) T12 body
THORACIC_GAP = DISC
RIBCAGE_STERNAL_NOTCH = [-0.001702, 0.328694, 0.0]  # ribcage frame; Arm26's base origin is its notch


def tr(t, R=None):
    return {"R": R or I3, "t": list(t)}


def compose(a, b):  # a after b
    R = [[sum(a["R"][i][k] * b["R"][k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    t = [sum(a["R"][i][k] * b["t"][k] for k in range(3)) + a["t"][i] for i in range(3)]
    return {"R": R, "t": t}


def apply(T, p):
    return [T["R"][i][0] * p[0] + T["R"][i][1] * p[1] + T["R"][i][2] * p[2] + T["t"][i]
            for i in range(3)]


def lumbar_body(V):
    xmax = max(p[0] for p in V)
    return [i for i, p in enumerate(V) if p[0] >= xmax - BODY_DEPTH]


def placements(src):
    """Pose of each right/unpaired part in the pelvis frame (OpenSim axes)."""
    P = {"pelvis_r": tr([0, 0, 0]), "sacrum": tr([0, 0, 0])}
    P["femur_r"] = tr(HIP_R)
    P["tibia_r"] = compose(P["femur_r"], tr(KNEE))
    # lumbar stack, L5 up: each body's foot centre DISC above the previous body's top
    below_top = S1_TOP[1]
    x0 = S1_TOP[0]
    for k in (5, 4, 3, 2, 1):
        name = "lumbar%d" % k
        V = src[name][0]
        body = [V[i] for i in lumbar_body(V)]
        cx = sum(p[0] for p in body) / len(body)
        ybot = min(p[1] for p in body)
        ytop = max(p[1] for p in body)
        t = [x0 + LORDOSIS_X[name] - cx, below_top + DISC - ybot, 0.0]
        P[name] = tr(t)
        below_top = ytop + t[1]
        l1_centre_x = x0 + LORDOSIS_X[name]
    # rib cage: the foot of T12 (ribcage frame) a disc above L1's body, in line with it
    P["ribcage"] = tr([l1_centre_x - T12_IN_RIBCAGE[0],
                       below_top + THORACIC_GAP - T12_IN_RIBCAGE[1], 0.0])
    base = compose(P["ribcage"], tr(RIBCAGE_STERNAL_NOTCH))
    P["clavicle_r"] = compose(base, CLAVICLE_IN_BASE)
    P["scapula_r"] = compose(base, SCAPULA_IN_BASE)
    P["humerus_r"] = compose(base, tr(SHOULDER))
    P["ulna_r"] = compose(P["humerus_r"], tr(ELBOW))
    P["_base"] = base
    return P


def to_world(p):
    """pelvis frame (OpenSim axes) -> osteon world: (x, y, z) = (Z, Y + height, -X)."""
    return [p[2], p[1] + PELVIS_HEIGHT, -p[0]]


# ---------------------------------------------------------------------------------------------
# Region rules, for right parts in their own source frame. A rule is {"part": ..., "all": [...]}
# (every condition holds) or {"parts": [...]} (every vertex of those parts), or a list of rules
# (union). Conditions:
#   {"sphere": [cx,cy,cz], "r_min": a, "r_max": b}  distance to the point in [a, b]
#   {"cone": [cx,cy,cz], "dir": [dx,dy,dz], "max_deg": t}  angle from dir, seen from the point, <= t
#   {"plane": [nx,ny,nz], "ge": c}  (or "le": c)  n . p >= c (<= c)
#   {"component": "largest"} / {"component": "not_largest"}  connected pieces of the part's mesh
#   {"body_of_vertebra": true}  the front BODY_DEPTH of the vertebra (lumbar_body above)
# The regions of the left side are generated from the right ones (see mirrored_rules).
RULES = {
    "pelvis": [{"parts": ["pelvis_r", "pelvis_l", "sacrum"]}],
    # iliac wing: the hemipelvis above the acetabulum's roof (hip centre y -0.0661 + 0.035)
    "ilium_r": {"part": "pelvis_r", "all": [{"plane": [0, 1, 0], "ge": -0.031}]},
    "l4_body": {"part": "lumbar4", "all": [{"body_of_vertebra": True}]},
    "lumbar_spine": [{"parts": ["lumbar1", "lumbar2", "lumbar3", "lumbar4", "lumbar5"]}],
    "ribs": [{"parts": ["ribcage"]}],
    "ribs_r": {"part": "ribcage", "all": [{"component": "not_largest"}, {"plane": [0, 0, 1], "ge": 0.0}]},
    "ribs_l": {"part": "ribcage", "all": [{"component": "not_largest"}, {"plane": [0, 0, 1], "le": 0.0}]},
    # clavicle (frame origin = sternoclavicular joint, length along +Z, 0..0.125 m)
    "clavicle_sternal_r": {"part": "clavicle_r", "all": [{"plane": [0, 0, 1], "le": 0.030}]},
    "clavicle_acromial_r": {"part": "clavicle_r", "all": [{"plane": [0, 0, 1], "ge": 0.097}]},
    "scapula_inferior_r": {"part": "scapula_r", "all": [{"sphere": [-0.0930, -0.1410, -0.0540], "r_min": 0, "r_max": 0.030}]},
    "scapula_superior_r": {"part": "scapula_r", "all": [{"sphere": [-0.0780, -0.0050, -0.0700], "r_min": 0, "r_max": 0.030}]},
    "humerus_head_r": {"part": "humerus_r", "all": [{"sphere": [0, 0, 0], "r_min": 0.0, "r_max": 0.0265},
                                                    {"cone": [0, 0, 0], "dir": [-0.5, 0.6, -0.6], "max_deg": 75}]},
    "humerus_condyle_medial_r": {"part": "humerus_r", "all": [{"plane": [0, 1, 0], "le": -0.265},
                                                              {"plane": [0, 0, 1], "le": -0.0123}]},
    "humerus_condyle_lateral_r": {"part": "humerus_r", "all": [{"plane": [0, 1, 0], "le": -0.265},
                                                               {"plane": [0, 0, 1], "ge": -0.0123}]},
    "ulna_trochlea_r": {"part": "ulna_r", "all": [{"sphere": [0, 0, 0], "r_min": 0, "r_max": 0.018}]},
    "ulna_head_r": {"part": "ulna_r", "all": [{"plane": [0, 1, 0], "le": -0.225}]},
    "femur_head_r": {"part": "femur_r", "all": [{"sphere": [0, 0, 0], "r_min": 0.0, "r_max": 0.0260},
                                                {"cone": [0, 0, 0], "dir": [0.2, 0.6, -0.77], "max_deg": 80}]},
    "femur_condyle_medial_r": {"part": "femur_r", "all": [{"plane": [0, 1, 0], "le": -0.375},
                                                          {"plane": [0, 0, 1], "le": 0.0}]},
    "femur_condyle_lateral_r": {"part": "femur_r", "all": [{"plane": [0, 1, 0], "le": -0.375},
                                                           {"plane": [0, 0, 1], "ge": 0.0}]},
    "tibia_intercondylar_r": {"part": "tibia_r", "all": [{"plane": [0, 1, 0], "ge": -0.040},
                                                         {"plane": [0, 0, 1], "ge": -0.010},
                                                         {"plane": [0, 0, 1], "le": 0.016}]},
    "tibia_malleolus_r": {"part": "tibia_r", "all": [{"plane": [0, 1, 0], "le": -0.385},
                                                     {"plane": [0, 0, 1], "le": -0.008}]},
}
REGION_ORDER = [
    "pelvis", "ilium_l", "ilium_r", "l4_body", "lumbar_spine", "ribs", "ribs_l", "ribs_r",
    "clavicle_sternal_l", "clavicle_sternal_r", "clavicle_acromial_l", "clavicle_acromial_r",
    "scapula_inferior_l", "scapula_inferior_r", "scapula_superior_l", "scapula_superior_r",
    "humerus_head_l", "humerus_head_r", "humerus_condyle_medial_l", "humerus_condyle_medial_r",
    "humerus_condyle_lateral_l", "humerus_condyle_lateral_r", "ulna_trochlea_l", "ulna_trochlea_r",
    "ulna_head_l", "ulna_head_r", "femur_head_l", "femur_head_r", "femur_condyle_medial_l",
    "femur_condyle_medial_r", "femur_condyle_lateral_l", "femur_condyle_lateral_r",
    "tibia_intercondylar_l", "tibia_intercondylar_r", "tibia_malleolus_l", "tibia_malleolus_r",
]


# ---------------------------------------------------------------------------------------------
def read_obj(path):
    V, F = [], []
    with open(path) as f:
        for line in f:
            s = line.split()
            if not s:
                continue
            if s[0] == "v":
                V.append([float(s[1]), float(s[2]), float(s[3])])
            elif s[0] == "f":
                idx = [int(t.split("/")[0]) - 1 for t in s[1:]]
                for k in range(1, len(idx) - 1):
                    F.append([idx[0], idx[k], idx[k + 1]])
    return V, F


def components(n, F):
    par = list(range(n))

    def find(a):
        while par[a] != a:
            par[a] = par[par[a]]
            a = par[a]
        return a
    for f in F:
        for b in f[1:]:
            ra, rb = find(f[0]), find(b)
            if ra != rb:
                par[max(ra, rb)] = min(ra, rb)
    comp = {}
    for i in range(n):
        comp.setdefault(find(i), []).append(i)
    return sorted(comp.values(), key=lambda c: c[0])


def holds(cond, i, p, ctx):
    if "sphere" in cond:
        d = math.dist(p, cond["sphere"])
        return cond["r_min"] <= d <= cond["r_max"]
    if "cone" in cond:
        v = [p[k] - cond["cone"][k] for k in range(3)]
        dn = math.sqrt(sum(x * x for x in cond["dir"]))
        vn = math.sqrt(sum(x * x for x in v))
        if vn == 0:
            return True
        c = sum(v[k] * cond["dir"][k] for k in range(3)) / (vn * dn)
        return c >= math.cos(math.radians(cond["max_deg"]))
    if "plane" in cond:
        d = sum(cond["plane"][k] * p[k] for k in range(3))
        return d >= cond["ge"] if "ge" in cond else d <= cond["le"]
    if "component" in cond:
        return (i in ctx["largest"]) == (cond["component"] == "largest")
    if "body_of_vertebra" in cond:
        return i in ctx["body"]
    raise ValueError(cond)


def region_local(rule, src):
    """-> (part, sorted local indices) or a list of (part, indices) for unions."""
    out = []
    for r in (rule if isinstance(rule, list) else [rule]):
        if "parts" in r:
            for part in r["parts"]:
                out.append((part, list(range(len(src[part][0])))))
            continue
        V, F = src[r["part"]]
        ctx = {}
        if any("component" in c for c in r["all"]):
            ctx["largest"] = set(max(components(len(V), F), key=len))
        if any("body_of_vertebra" in c for c in r["all"]):
            ctx["body"] = set(lumbar_body(V))
        out.append((r["part"], [i for i, p in enumerate(V) if all(holds(c, i, p, ctx) for c in r["all"])]))
    return out


def mirrored_rules():
    rules = dict(RULES)
    for name, r in RULES.items():
        if name.endswith("_r") and isinstance(r, dict) and r["part"].endswith("_r"):
            rules[name[:-2] + "_l"] = dict(r, part=r["part"][:-2] + "_l")
    return rules


# ---------------------------------------------------------------------------------------------
def build(srcdir):
    raw = {}
    for part, fn, _, _, _ in PARTS:
        raw.setdefault(fn, read_obj(os.path.join(srcdir, fn)))
    src = {}  # part -> (vertices, triangles) in the part's own right-side source frame
    for part, fn, _, _, _ in PARTS:
        src[part] = raw[fn]
    pl = placements(src)
    parts = {}  # part -> (world vertices, triangles)
    for part, fn, _, _, mirror in PARTS:
        V, F = raw[fn]
        T = pl[mirror or part]
        W = [apply(T, p) for p in V]
        if mirror:
            W = [[p[0], p[1], -p[2]] for p in W]
            F = [[f[0], f[2], f[1]] for f in F]
        parts[part] = ([to_world(p) for p in W], F)
    offsets, n = {}, 0
    for part, *_ in PARTS:
        offsets[part] = n
        n += len(parts[part][0])
    rules = mirrored_rules()
    regions, local = {}, {}
    for name in REGION_ORDER:
        loc = region_local(rules[name], src)
        local[name] = loc
        idx = sorted(set(offsets[p] + i for p, ii in loc for i in ii))
        regions[name] = idx
    return {"src": src, "parts": parts, "offsets": offsets, "n": n, "regions": regions,
            "local": local, "placements": pl}


def fmt(x):
    s = "%.6f" % x
    s = s.rstrip("0").rstrip(".") if "." in s else s
    return "0" if s in ("-0", "") else s


def write_obj(path, part, V, F, note):
    lines = ["# osteon template part %s (osteon world frame: +X patient's right, +Y up, +Z back; metres)" % part,
             "# %s" % note,
             "# Bone geometry from OpenSim models (opensim-org/opensim-models), CC BY 3.0; see CREDITS.md"]
    lines += ["v %s %s %s" % tuple(fmt(c) for c in p) for p in V]
    lines += ["f %d %d %d" % (f[0] + 1, f[1] + 1, f[2] + 1) for f in F]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def write_manifest(path, M):
    out = ['{"format": "osteon-anatomy/1",',
           ' "comment": "osteon template: OpenSim bone meshes (CC BY 3.0, see CREDITS.md) assembled standing; regions by the rules of make_template.py; docs/template.md",',
           ' "units": "m",',
           ' "meshes": [' + ", ".join('"%s.obj"' % p for p, *_ in PARTS) + '],',
           ' "vertex_count": %d,' % M["n"],
           ' "regions": {']
    items = []
    for name in REGION_ORDER:
        idx = M["regions"][name]
        rows = []
        for k in range(0, len(idx), 20):
            rows.append(", ".join(str(i) for i in idx[k:k + 20]))
        items.append('  "%s": [\n   %s]' % (name, ",\n   ".join(rows)))
    out.append(",\n".join(items))
    out.append(' },')
    out.append(' "skin": {')
    sk = []
    for bone, plist in SKIN:
        rng = []
        for p in plist:
            a = M["offsets"][p]
            rng.append("[%d, %d]" % (a, a + len(M["parts"][p][0]) - 1))
        sk.append('  "%s": [%s]' % (bone, ", ".join(rng)))
    out.append(",\n".join(sk))
    out.append(' }')
    out.append('}')
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


# ---------------------------------------------------------------------------------------------
PALETTE = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
           "#bcbd22", "#7f7f7f"]
VIEWS = [("back view (looking along -Z: +X, the patient's right, to the right; +Y up)", 0, 1, 1.0),
         ("right side view (looking along -X: -Z, the patient's front, to the right; +Y up)", 2, 1, -1.0)]


def svg_views(items, tris, width_px=420, title=""):
    """items: list of (label, colour, [points]) drawn as dots; tris: list of (colour, [p,q,r])."""
    allp = [p for _, _, pts in items for p in pts] + [p for _, t in tris for p in t]
    out = []
    pad = 30
    panels = []
    for label, h, v, sgn in VIEWS:
        hs = [sgn * p[h] for p in allp]
        vs = [p[v] for p in allp]
        panels.append((label, h, v, sgn, min(hs), max(hs), min(vs), max(vs)))
    span = max(max(pn[5] - pn[4], pn[7] - pn[6]) for pn in panels) or 1.0
    s = (width_px - 2 * pad) / span
    height = max((pn[7] - pn[6]) * s for pn in panels) + 2 * pad + 40
    legend_h = 18 * len(items) + 10
    W, H = 2 * width_px, int(math.ceil(height + legend_h))
    out.append('<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" viewBox="0 0 %d %d" font-family="sans-serif" font-size="11">' % (W, H, W, H))
    out.append('<rect width="100%" height="100%" fill="white"/>')
    out.append('<text x="8" y="16" font-size="13">%s</text>' % title)
    for k, (label, h, v, sgn, h0, h1, v0, v1) in enumerate(panels):
        ox = k * width_px + pad + ((width_px - 2 * pad) - (h1 - h0) * s) / 2
        oy = 40 + pad + (v1 - v0) * s

        def P(p):
            return (ox + (sgn * p[h] - h0) * s, oy - (p[v] - v0) * s)
        out.append('<text x="%d" y="32">%s</text>' % (k * width_px + 8, label))
        bycol = {}
        for col, t in tris:
            q = [P(p) for p in t]
            bycol.setdefault(col, []).append("M%.0f %.0fL%.0f %.0fL%.0f %.0fZ" % (
                q[0][0], q[0][1], q[1][0], q[1][1], q[2][0], q[2][1]))
        for col in sorted(bycol):
            out.append('<path d="%s" fill="none" stroke="%s" stroke-width="0.4"/>' % ("".join(bycol[col]), col))
        for lab, col, pts in reversed(items):
            r = 1.2 if col == "#bbbbbb" else 2.2
            d = "".join("M%.1f %.1fh0" % P(p) for p in pts)
            out.append('<path d="%s" stroke="%s" stroke-width="%.1f" stroke-linecap="round"/>' % (d, col, 2 * r))
        # 5 cm scale bar
        out.append('<path d="M%.1f %.1fh%.1f" stroke="black" stroke-width="2"/><text x="%.1f" y="%.1f">5 cm</text>' % (
            k * width_px + pad, oy + 14, 0.05 * s, k * width_px + pad + 0.05 * s + 4, oy + 18))
    y = height + 4
    for lab, col, pts in items:
        out.append('<circle cx="14" cy="%.1f" r="5" fill="%s"/><text x="24" y="%.1f">%s</text>' % (y, col, y + 4, lab))
        y += 18
    out.append('</svg>')
    return "\n".join(out) + "\n"


def part_figure(M, part):
    V, F = M["parts"][part]
    off = M["offsets"][part]
    items, used = [], set()
    k = 0
    for name in REGION_ORDER:
        loc = [i - off for i in M["regions"][name] if off <= i < off + len(V)]
        if not loc or name in ("pelvis", "lumbar_spine", "ribs"):
            continue
        items.append(("%s: %d vertices" % (name, len(loc)), PALETTE[k % len(PALETTE)], [V[i] for i in loc]))
        used.update(loc)
        k += 1
    whole = [name for name in ("pelvis", "lumbar_spine", "ribs")
             if any(off <= i < off + len(V) for i in M["regions"][name])]
    rest = [V[i] for i in range(len(V)) if i not in used]
    items.append(("other vertices%s" % ((" (all in " + ", ".join(whole) + ")") if whole else ""), "#bbbbbb", rest))
    tris = [("#cccccc", [V[a], V[b], V[c]]) for a, b, c in F]
    return svg_views(items, tris, title="osteon template: %s (%d vertices, %d triangles), osteon world frame, metres" % (part, len(V), len(F)))


def body_figure(M):
    tris, items = [], []
    for k, (part, *_) in enumerate(PARTS):
        V, F = M["parts"][part]
        col = PALETTE[k % len(PALETTE)]
        tris += [(col, [V[a], V[b], V[c]]) for a, b, c in F]
    return svg_views(items, tris, width_px=520, title="osteon template: the 21 parts assembled (osteon world frame, metres)")


# ---------------------------------------------------------------------------------------------
# --check: the seed's frames computed exactly as the recipe says, from the written template.
REST = {  # README, "The frames, as the seed defines them"
    "hips": ("+X", "+Y", "+Z"), "lower_spine": ("+X", "+Y", "+Z"), "chest": ("+X", "+Y", "+Z"),
    "shoulder_l": ("-Z", "-X", "+Y"), "shoulder_r": ("+Z", "+X", "+Y"),
    "upper_arm_l": ("+X", "-Y", "-Z"), "upper_arm_r": ("+X", "-Y", "-Z"),
    "forearm_l": ("-X", "-Y", "+Z"), "forearm_r": ("-X", "-Y", "+Z"),
    "thigh_l": ("-X", "-Y", "+Z"), "thigh_r": ("-X", "-Y", "+Z"),
    "shin_l": ("-X", "-Y", "+Z"), "shin_r": ("-X", "-Y", "+Z"),
}


def solve(A, b):
    n = len(b)
    M = [row[:] + [b[i]] for i, row in enumerate(A)]
    for c in range(n):
        piv = max(range(c, n), key=lambda r: abs(M[r][c]))
        M[c], M[piv] = M[piv], M[c]
        for r in range(n):
            if r != c:
                f = M[r][c] / M[c][c]
                for k in range(c, n + 1):
                    M[r][k] -= f * M[c][k]
    return [M[i][n] / M[i][i] for i in range(n)]


def sphere_fit(P):
    n = len(P)
    m = [sum(p[k] for p in P) / n for k in range(3)]
    sc = max(math.dist(p, m) for p in P)
    Q = [[(p[k] - m[k]) / sc for k in range(3)] for p in P]
    # Kasa: |q|^2 = 2 c.q + d
    A = [[0.0] * 4 for _ in range(4)]
    b = [0.0] * 4
    for q in Q:
        row = [2 * q[0], 2 * q[1], 2 * q[2], 1.0]
        y = q[0] ** 2 + q[1] ** 2 + q[2] ** 2
        for i in range(4):
            b[i] += row[i] * y
            for j in range(4):
                A[i][j] += row[i] * row[j]
    c0, c1, c2, d = solve(A, b)
    c = [c0, c1, c2]
    r = math.sqrt(d + sum(x * x for x in c))
    lam = 1e-3
    def cost(c, r):
        return sum((math.dist(q, c) - r) ** 2 for q in Q)
    for _ in range(100):  # Levenberg-Marquardt on the geometric residuals
        JtJ = [[0.0] * 4 for _ in range(4)]
        Jtr = [0.0] * 4
        for q in Q:
            dq = math.dist(q, c)
            row = [-(q[k] - c[k]) / dq for k in range(3)] + [-1.0]
            res = dq - r
            for i in range(4):
                Jtr[i] += row[i] * res
                for j in range(4):
                    JtJ[i][j] += row[i] * row[j]
        for i in range(4):
            JtJ[i][i] *= 1 + lam
        step = solve(JtJ, [-x for x in Jtr])
        cn = [c[k] + step[k] for k in range(3)]
        rn = r + step[3]
        if cost(cn, rn) < cost(c, r):
            c, r, lam = cn, rn, lam / 3
        else:
            lam *= 4
        if max(abs(x) for x in step) < 1e-14:
            break
    centre = [c[k] * sc + m[k] for k in range(3)]
    res = [math.dist(p, centre) - r * sc for p in P]
    mean_dir = [sum(p[k] - centre[k] for p in P) for k in range(3)]
    md = math.sqrt(sum(x * x for x in mean_dir))
    cap = max(math.degrees(math.acos(max(-1.0, min(1.0, sum((p[k] - centre[k]) * mean_dir[k] for k in range(3)) / (md * math.dist(p, centre)))))) for p in P)
    return centre, r * sc, math.sqrt(sum(e * e for e in res) / n), cap


def sub(a, b):
    return [a[k] - b[k] for k in range(3)]


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(a[k] * b[k] for k in range(3))


def frames(verts, regions, recipe):
    bones = []
    for b in recipe["bones"]:
        for side in b.get("sides", [None]):
            def sub_s(x):
                return json.loads(json.dumps(x).replace("{side}", side)) if side else x
            bones.append((sub_s(b), side))
    def bary(names):
        idx = sorted(set(i for n in names for i in regions[n]))
        return [sum(verts[i][k] for i in idx) / len(idx) for k in range(3)]
    centre, fit = {}, {}
    for b, side in bones:
        c = b["centre"]
        if "barycentre" in c:
            centre[b["name"]] = bary(c["barycentre"])
        else:
            P = [verts[i] for n in c["sphere_fit"] for i in regions[n]]
            cen, r, rms, cap = sphere_fit(P)
            if len(P) < 4 or cap < recipe["sphere_fit"]["min_cap_half_angle_deg"]:
                raise ValueError("%s: sphere fit refused (points %d, cap %.1f)" % (b["name"], len(P), cap))
            centre[b["name"]] = cen
            fit[b["name"]] = {"radius": r, "rms": rms, "cap_half_angle_deg": cap, "points": len(P)}
    out = []
    for b, side in bones:
        c = centre[b["name"]]
        to = b["primary"]["to"]
        if "bone" in to:
            tgt = centre[to["bone"]]
        elif "midpoint" in to:
            tgt = [(centre[to["midpoint"][0]][k] + centre[to["midpoint"][1]][k]) / 2 for k in range(3)]
        else:
            tgt = bary(to["barycentre"])
        p = unit(sub(tgt, c))
        s = b["secondary"]
        fr, tt = s["from"], s["to"]
        if side == "r" and s.get("on_right", "same") == "reverse":
            fr, tt = tt, fr
        v = sub(bary(tt), bary(fr))
        v = unit([v[k] - dot(v, p) * p[k] for k in range(3)])
        ax = {b["primary"]["axis"]: p, s["axis"]: v}
        order = {"x": ("y", "z"), "y": ("z", "x"), "z": ("x", "y")}
        a1, a2 = order[b["cross"]]
        ax[b["cross"]] = cross(ax[a1], ax[a2])
        out.append({"name": b["name"], "centre": c, "x": ax["x"], "y": ax["y"], "z": ax["z"],
                    "fit": fit.get(b["name"])})
    return out


def axis_vec(s):
    v = [0.0, 0.0, 0.0]
    v["XYZ".index(s[1])] = 1.0 if s[0] == "+" else -1.0
    return v


# The shoulders' limit is wider, not their regions wrong: the real clavicle's chord (sternoclavicular
# to acromioclavicular end) runs about 15 deg backward and 12 deg upward, and Arm26 places the
# scapula with its medial border tilted about 21 deg forward at the top (the superior angle in front
# of the inferior angle); the idealised table of the README has neither (docs/template.md).
SHOULDER_LIMIT_DEG = 30.0


def check(M):
    recipe = json.load(open(os.path.join(ROOT, "anatomy", "data", "seed_recipe.json")))
    # read the written template back, as osteon would
    man = json.load(open(os.path.join(HERE, "template.json")))
    verts = []
    for mesh in man["meshes"]:
        verts += read_obj(os.path.join(HERE, mesh))[0]
    ok = True
    if len(verts) != man["vertex_count"]:
        print("FAIL vertex_count")
        ok = False
    missing = [n for n in REGION_ORDER if not man["regions"].get(n)]
    if missing:
        print("FAIL empty or missing regions:", missing)
        return False
    try:
        F = frames(verts, man["regions"], recipe)
    except Exception as e:  # noqa
        print("FAIL frames:", e)
        return False
    print("(a) all %d bones compute" % len(F))
    print("(b) axes against the README's rest orientations (limit 20 deg, shoulders %.0f deg):" % SHOULDER_LIMIT_DEG)
    worst = 0.0
    for f in F:
        lim = SHOULDER_LIMIT_DEG if f["name"].startswith("shoulder") else 20.0
        angs = [math.degrees(math.acos(max(-1.0, min(1.0, dot(f[a], axis_vec(REST[f["name"]][k])))))) for k, a in enumerate("xyz")]
        worst = max(worst, max(angs))
        flag = ("ok" if max(angs) <= lim else "FAIL") + ("" if lim == 20.0 else " (limit %.0f)" % lim)
        ok &= max(angs) <= lim
        extra = ""
        if f["fit"]:
            extra = "  fit r %.2f mm rms %.2f mm cap %.1f deg, %d points" % (
                f["fit"]["radius"] * 1e3, f["fit"]["rms"] * 1e3, f["fit"]["cap_half_angle_deg"], f["fit"]["points"])
        print("  %-12s centre (%7.4f %7.4f %7.4f)  x %5.1f  y %5.1f  z %5.1f deg  %s%s" % (
            f["name"], f["centre"][0], f["centre"][1], f["centre"][2], angs[0], angs[1], angs[2], flag, extra))
    print("  worst axis %.1f deg" % worst)
    print("(c) joint centres:")
    pl = M["placements"]
    hip = to_world(HIP_R)
    gh = to_world(pl["humerus_r"]["t"])
    targets = {"thigh_r": (hip, 0.002), "thigh_l": ([-hip[0], hip[1], hip[2]], 0.002),
               "upper_arm_r": (gh, 0.003), "upper_arm_l": ([-gh[0], gh[1], gh[2]], 0.003)}
    for f in F:
        if f["name"] in targets:
            t, lim = targets[f["name"]]
            d = math.dist(f["centre"], t)
            ok &= d <= lim
            print("  %-12s sphere centre %.2f mm from the placed joint centre (limit %.0f mm) %s" % (
                f["name"], d * 1e3, lim * 1e3, "ok" if d <= lim else "FAIL"))
    print("check:", "PASS" if ok else "FAIL")
    return ok


def main(argv):
    src = DEFAULT_SRC
    if "--src" in argv:
        src = argv[argv.index("--src") + 1]
    M = build(src)
    for part, fn, vtp, model, mirror in PARTS:
        V, F = M["parts"][part]
        note = "from %s (%s, %s)%s, placed as in docs/template.md" % (
            fn, vtp, model, (", mirrored (OpenSim Z negated, winding reversed)" if mirror else ""))
        write_obj(os.path.join(HERE, part + ".obj"), part, V, F, note)
    write_manifest(os.path.join(HERE, "template.json"), M)
    figdir = os.path.join(ROOT, "docs", "template")
    os.makedirs(figdir, exist_ok=True)
    for part, _, _, _, mirror in PARTS:
        if mirror:  # a left part's figure is its right part's, mirrored
            continue
        with open(os.path.join(figdir, part + ".svg"), "w") as f:
            f.write(part_figure(M, part))
    with open(os.path.join(figdir, "body.svg"), "w") as f:
        f.write(body_figure(M))
    if "--counts" in argv or "--check" in argv:
        print("vertices: %d" % M["n"])
        for name in REGION_ORDER:
            print("  %-28s %5d" % (name, len(M["regions"][name])))
        pl = M["placements"]
        for k in ["lumbar5", "lumbar4", "lumbar3", "lumbar2", "lumbar1", "ribcage", "_base", "clavicle_r", "scapula_r", "humerus_r", "ulna_r", "femur_r", "tibia_r"]:
            print("  placement %-10s t (pelvis frame, OpenSim axes) = (%.4f, %.4f, %.4f)" % ((k,) + tuple(pl[k]["t"])))
    if "--check" in argv:
        return 0 if check(M) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
