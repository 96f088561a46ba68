#!/usr/bin/env python3
"""The many-room maze of issue 10 (16×16 rooms of 4 m, 10 cm walls, doorways, ~4,500 ceiling panels
and wall sconces, 64 point lights) for shadowguide and Mitsuba 3, and the comparison of the two.

    pip install mitsuba numpy
    python3 tools/maze_vs_mitsuba.py OUTDIR [WIDTH HEIGHT]            # writes OUTDIR/maze16.gltf
    SPP=4096 python3 tools/maze_vs_mitsuba.py OUTDIR 320 200 --mitsuba  # and OUTDIR/mitsuba.exr
    shadowguide render OUTDIR/maze16.gltf --backend cpu --materials lambert --max-depth 1 \
        --spp 256 --width 320 --height 200 --sampler hierarchy --out OUTDIR/ours.exr   # (and --seed 1)
    python3 tools/maze_vs_mitsuba.py --compare OUTDIR/ours.exr OUTDIR/mitsuba.exr OUTDIR/ours_seed1.exr

PANEL (metres, default 0.005) sets how far the panels hang below the ceiling and the sconces stand
off the walls; PANEL=0 makes them coplanar. Mitsuba: scalar_rgb, path integrator, max_depth 2
(direct light), one-sided area emitters, diffuse (Lambert) BSDFs, box pixel filter. The comparison
buckets pixels by a third, independent render, so that neither image's noise biases the buckets.
"""
import json, base64, struct, random, sys, os
import numpy as np

if "--compare" in sys.argv:
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    load = lambda p: np.array(mi.Bitmap(p).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False))
    ours, ref, third = (load(p) for p in sys.argv[sys.argv.index("--compare") + 1:][:3])
    diff = (ours - ref).mean(2)
    print(f"total ours/mitsuba {ours.mean() / ref.mean():.4f} ± {diff.std() / np.sqrt(diff.size) / ref.mean():.4f}")
    lum = third.mean(2)
    for lo, hi in [(0, 0.02), (0.02, 0.05), (0.05, 0.1), (0.1, 0.3), (0.3, 1), (1, 1e9)]:
        m = (lum >= lo) & (lum < hi)
        if m.sum() > 1:
            se = diff[m].std() / np.sqrt(m.sum()) / ref.mean(2)[m].mean()
            print(f"  luminance [{lo}, {hi}): {m.sum():6d} px, ours/mitsuba {ours[m].mean() / ref[m].mean():.4f} ± {se:.4f}")
    sys.exit(0)
random.seed(7)
PANEL = float(os.environ.get('PANEL', '0.005'))  # ceiling panels this far below the ceiling
SCONCE = float(os.environ.get('SCONCE', str(PANEL)))  # wall sconces this far off the wall
N, S, T, H = 16, 4.0, 0.1, 2.5
DOOR_W, DOOR_H = 0.9, 2.0
groups = {}  # material name -> (list of triangles (3x3), material dict)
def mat(name, **m):
    if name not in groups: groups[name] = ([], m)
    return name
def quad(name, a, b, c, d):  # counter-clockwise seen from the front
    groups[name][0].extend([(a, b, c), (a, c, d)])
def box(name, lo, hi):
    x0,y0,z0 = lo; x1,y1,z1 = hi
    P = lambda x,y,z: (x,y,z)
    quad(name, P(x0,y0,z0), P(x0,y1,z0), P(x1,y1,z0), P(x1,y0,z0))  # -z
    quad(name, P(x0,y0,z1), P(x1,y0,z1), P(x1,y1,z1), P(x0,y1,z1))  # +z
    quad(name, P(x0,y0,z0), P(x0,y0,z1), P(x0,y1,z1), P(x0,y1,z0))  # -x
    quad(name, P(x1,y0,z0), P(x1,y1,z0), P(x1,y1,z1), P(x1,y0,z1))  # +x
    quad(name, P(x0,y0,z0), P(x1,y0,z0), P(x1,y0,z1), P(x0,y0,z1))  # -y
    quad(name, P(x0,y1,z0), P(x0,y1,z1), P(x1,y1,z1), P(x1,y1,z0))  # +y
mat("wall", base=[0.5,0.5,0.5]); mat("floor", base=[0.45,0.45,0.45]); mat("ceiling", base=[0.6,0.6,0.6])
L = N*S
quad("floor", (0,0,0), (0,0,L), (L,0,L), (L,0,0))
quad("ceiling", (0,H,0), (L,H,0), (L,H,L), (0,H,L))
# Spanning-tree doors.
east = {}; north = {}
visited = {(0,0)}; stack = [(0,0)]
while stack:
    i,j = stack[-1]
    nb = [(a,b) for a,b in ((i+1,j),(i-1,j),(i,j+1),(i,j-1)) if 0<=a<N and 0<=b<N and (a,b) not in visited]
    if not nb: stack.pop(); continue
    a,b = random.choice(nb); along = random.uniform(0.8, S-0.8)
    if a != i: east[(min(i,a), j)] = along
    else: north[(i, min(j,b))] = along
    visited.add((a,b)); stack.append((a,b))
h = T/2
def wall(along_z, line, f, t, door):
    def piece(a, b, y0, y1):
        if along_z: box("wall", (line-h, y0, a), (line+h, y1, b))
        else: box("wall", (a, y0, line-h), (b, y1, line+h))
    if door is None: piece(f, t, 0, H)
    else:
        l, r = door-DOOR_W/2, door+DOOR_W/2
        piece(f, l, 0, H); piece(r, t, 0, H); piece(l, r, DOOR_H, H)
for k in range(N+1):
    line = k*S; inner = 0 < k < N
    for m in range(N):
        f = m*S
        d = east.get((k-1, m)) if inner else None
        wall(True, line, f-h, f+S+h, None if d is None else f+d)
        d = north.get((m, k-1)) if inner else None
        wall(False, line, f-h, f+S+h, None if d is None else f+d)
# Ceiling panels, coplanar with the ceiling, facing down; sconces on walls, coplanar, facing in.
colours = [[1.0,0.9,0.7],[0.8,0.9,1.0],[1.0,1.0,1.0],[1.0,0.7,0.5]]
strengths = [2.0, 5.0, 10.0, 20.0]
def emitter():
    c = random.choice(colours); s = random.choice(strengths)
    name = "lamp %d" % len(groups)
    mat(name, base=[0,0,0], emission=[c[0]*s, c[1]*s, c[2]*s])
    return name
points = []
for j in range(N):
    for i in range(N):
        x0, z0 = i*S, j*S
        for _ in range(random.randint(5, 9)):
            cx, cz, hw = x0 + random.uniform(0.6, S-0.6), z0 + random.uniform(0.6, S-0.6), random.uniform(0.1, 0.25)
            e = emitter()
            y = H - PANEL
            quad(e, (cx-hw,y,cz-hw), (cx+hw,y,cz-hw), (cx+hw,y,cz+hw), (cx-hw,y,cz+hw))
        # Two sconces on the room's south (z = z0 + h) and west (x = x0 + h) wall faces.
        cx = x0 + random.uniform(0.5, S-0.5); e = emitter()
        z = z0 + h + SCONCE
        quad(e, (cx-0.1,1.6,z), (cx+0.1,1.6,z), (cx+0.1,1.9,z), (cx-0.1,1.9,z))
        cz = z0 + random.uniform(0.5, S-0.5); e = emitter()
        x = x0 + h + SCONCE
        quad(e, (x,1.6,cz+0.1), (x,1.6,cz-0.1), (x,1.9,cz-0.1), (x,1.9,cz+0.1))
for _ in range(64):
    i, j = random.randrange(N), random.randrange(N)
    points.append(((i*S + random.uniform(0.5,S-0.5), 2.0, j*S + random.uniform(0.5,S-0.5)), random.uniform(1.0, 8.0)))
eye = np.array([7*S+0.7, 1.6, 7*S+0.6]); target = np.array([7*S+3.5, 1.0, 7*S+3.7])
W, HGT, YFOV = int(sys.argv[2]) if len(sys.argv) > 3 else 320, int(sys.argv[3]) if len(sys.argv) > 3 else 200, 1.0
out = sys.argv[1]
# ---- glTF
buf = bytearray(); meshes = []; materials = []; accessors = []; views = []
for name, (tris, m) in groups.items():
    pos = np.array(tris, dtype=np.float32).reshape(-1, 3)
    views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": pos.nbytes}); buf += pos.tobytes()
    accessors.append({"bufferView": len(views)-1, "componentType": 5126, "count": len(pos), "type": "VEC3",
                      "min": pos.min(0).tolist(), "max": pos.max(0).tolist()})
    md = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": m["base"] + [1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}
    if "emission" in m:
        e = m["emission"]; s = max(e); md["emissiveFactor"] = [c/s for c in e]
        md["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": s}}
    materials.append(md)
    meshes.append({"primitives": [{"attributes": {"POSITION": len(accessors)-1}, "material": len(materials)-1}]})
nodes = [{"mesh": i} for i in range(len(meshes))]
lights = []
for p, I in points:
    lights.append({"type": "point", "color": [1,1,1], "intensity": I})
    nodes.append({"translation": list(p), "extensions": {"KHR_lights_punctual": {"light": len(lights)-1}}})
back = (eye - target) / np.linalg.norm(eye - target); right = np.cross([0,1,0], back); right /= np.linalg.norm(right); up = np.cross(back, right)
M = np.eye(4); M[:3,0] = right; M[:3,1] = up; M[:3,2] = back; M[:3,3] = eye
nodes.append({"camera": 0, "matrix": M.T.flatten().tolist()})
doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes,
       "meshes": meshes, "materials": materials, "accessors": accessors, "bufferViews": views,
       "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buf)).decode()}],
       "cameras": [{"type": "perspective", "perspective": {"yfov": YFOV, "znear": 0.01, "aspectRatio": W/HGT}}],
       "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_emissive_strength"],
       "extensions": {"KHR_lights_punctual": {"lights": lights}}}
json.dump(doc, open(os.path.join(out, "maze16.gltf"), "w"))
print("triangles", sum(len(t) for t, _ in groups.values()), "emitters", sum(len(t) for n, (t, m) in groups.items() if "emission" in m), "points", len(points))
# ---- Mitsuba
if "--mitsuba" in sys.argv:
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    spp = int(os.environ.get("SPP", "256"))
    scene = {"type": "scene", "integrator": ({"type": "path", "max_depth": 2, "hide_emitters": False} if not os.environ.get("DIRECT") else {"type": "direct", "emitter_samples": 1, "bsdf_samples": int(os.environ["DIRECT"])}),
             "sensor": {"type": "perspective", "fov": float(np.degrees(YFOV)), "fov_axis": "y",
                        "to_world": mi.ScalarTransform4f().look_at(origin=eye.tolist(), target=target.tolist(), up=[0,1,0]),
                        "film": {"type": "hdrfilm", "width": W, "height": HGT, "rfilter": {"type": "box"}, "pixel_format": "rgb"},
                        "sampler": {"type": "independent", "sample_count": spp}}}
    for k, (name, (tris, m)) in enumerate(groups.items()):
        pos = np.array(tris, dtype=np.float32).reshape(-1, 3)
        path = os.path.join(out, "g%d.ply" % k)
        with open(path, "wb") as f:
            f.write(b"ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\nelement face %d\nproperty list uchar int vertex_indices\nend_header\n" % (len(pos), len(pos)//3))
            f.write(pos.tobytes())
            for t in range(len(pos)//3): f.write(struct.pack("<Biii", 3, 3*t, 3*t+1, 3*t+2))
        shape = {"type": "ply", "filename": path, "face_normals": True,
                 "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": m["base"]}}}
        if "emission" in m: shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": m["emission"]}}
        scene["shape%d" % k] = shape
    for k, (p, I) in enumerate(points):
        scene["point%d" % k] = {"type": "point", "position": list(p), "intensity": {"type": "rgb", "value": [I, I, I]}}
    sc = mi.load_dict(scene)
    img = mi.render(sc, spp=spp)
    mi.util.write_bitmap(os.path.join(out, "mitsuba.exr"), img)
    print("mitsuba mean", np.array(img).reshape(-1, 3).mean(0))
