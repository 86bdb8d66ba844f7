"""Renders a shadel scene file with Mitsuba 3, an independent renderer, for the check in
tests/independent.rs: the same geometry (the scene's OBJ meshes), Lambertian materials, sky and
suns, the same camera and the same path length, one ray through each pixel's centre (shadel's
references point-sample too).

Handles what the scenes it is used on hold: OBJ meshes (with an object's `emission` override),
`[sky] radiance` and `kind = "sun"` lights. Mitsuba's sun is a delta direction: give the scene a
small `angular_diameter`.

    python3 -m venv venv && venv/bin/pip install mitsuba numpy
    venv/bin/python benchmarks/independent/mitsuba_reference.py scenes/cornell-outdoors.toml \
        --spp 16384 --out tests/data/cornell-outdoors.mitsuba.exr
"""

import argparse
import math
import os
import tempfile
import tomllib

import mitsuba as mi
import numpy as np

mi.set_variant("llvm_ad_rgb")
import drjit as dr  # noqa: E402  (after the variant)


def read_mtl(path):
    kd, ke, name = {}, {}, None
    for line in open(path, encoding="utf-8", errors="replace"):
        w = line.split()
        if not w:
            continue
        if w[0] == "newmtl":
            name = w[1]
        elif w[0] == "Kd":
            kd[name] = [float(x) for x in w[1:4]]
        elif w[0] == "Ke":
            ke[name] = [float(x) for x in w[1:4]]
    return kd, ke


def read_obj(path):
    """Triangles by material name (polygons as fans, as shadel reads them)."""
    positions, by_material, material, kd, ke = [], {}, None, {}, {}
    for line in open(path, encoding="utf-8", errors="replace"):
        w = line.split()
        if not w:
            continue
        if w[0] == "v":
            positions.append([float(x) for x in w[1:4]])
        elif w[0] == "mtllib":
            kd, ke = read_mtl(os.path.join(os.path.dirname(path), " ".join(w[1:])))
        elif w[0] == "usemtl":
            material = w[1]
        elif w[0] == "f":
            idx = []
            for c in w[1:]:
                i = int(c.split("/")[0])
                idx.append(i - 1 if i > 0 else len(positions) + i)
            tris = by_material.setdefault(material, [])
            for k in range(1, len(idx) - 1):
                tris.append((idx[0], idx[k], idx[k + 1]))
    return positions, by_material, kd, ke


def scene_dict(scene_path):
    s = tomllib.load(open(scene_path, "rb"))
    base = os.path.dirname(scene_path)
    out = {"type": "scene"}
    tmp = tempfile.mkdtemp(prefix="shadel-mitsuba-")
    for k, obj in enumerate(s["object"]):
        positions, by_material, kd, ke = read_obj(os.path.join(base, obj["mesh"]))
        for name, tris in by_material.items():
            # One OBJ per material, its own vertices only.
            used = sorted({i for t in tris for i in t})
            remap = {v: j for j, v in enumerate(used)}
            file = os.path.join(tmp, f"o{k}_{name}.obj")
            with open(file, "w") as f:
                for v in used:
                    f.write("v %r %r %r\n" % tuple(positions[v]))
                for t in tris:
                    f.write("f %d %d %d\n" % tuple(remap[i] + 1 for i in t))
            shape = {
                "type": "obj",
                "filename": file,
                "face_normals": True,
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": kd.get(name, [0.8] * 3)}},
            }
            emission = obj.get("emission", ke.get(name, [0, 0, 0]))
            if max(emission) > 0:
                shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": emission}}
            out[f"shape_{k}_{name}"] = shape
    if "sky" in s:
        out["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": s["sky"]["radiance"]}}
    for k, light in enumerate(s.get("light", [])):
        assert light["kind"] == "sun", "only suns and a constant sky"
        d = np.array(light["direction"], dtype=float)
        d /= np.linalg.norm(d)
        out[f"sun_{k}"] = {
            "type": "directional",
            "direction": (-d).tolist(),  # Mitsuba's points the way the light travels
            "irradiance": {"type": "rgb", "value": light["irradiance"]},
        }
    bounces = s.get("render", {}).get("bounces", 2)
    # shadel's `bounces` counts indirect bounces after direct light; Mitsuba's max_depth the
    # segments of the longest path (2: direct light only).
    out["integrator"] = {"type": "path", "max_depth": bounces + 2, "hide_emitters": False}
    return s, out


def primary_rays(cam, w, h):
    """shadel's CameraFrame::ray_dir at every pixel centre (row 0 at the top)."""
    eye, target = np.array(cam["eye"], float), np.array(cam["target"], float)
    up0 = np.array(cam.get("up", [0.0, 1.0, 0.0]), float)
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, up0)
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    t = math.tan(math.radians(cam["fov_y"]) * 0.5)
    right, up = right * t * (w / h), up * t
    xs, ys = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    sx, sy = 2 * xs / w - 1, 1 - 2 * ys / h
    d = fwd[None, None, :] + sx[..., None] * right + sy[..., None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return eye, d.reshape(-1, 3)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--spp", type=int, default=16384)
    ap.add_argument("--size", type=int, nargs=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    s, d = scene_dict(a.scene)
    w, h = a.size or s.get("render", {}).get("size", [64, 64])
    scene = mi.load_dict(d)
    integrator = scene.integrator()
    eye, dirs = primary_rays(s["camera"], w, h)
    pixels = w * h
    per_pass = max(1, min(a.spp, (1 << 22) // pixels))
    total = np.zeros((pixels, 3))
    done = 0
    while done < a.spp:
        n = min(per_pass, a.spp - done)
        lanes = pixels * n
        sampler = mi.load_dict({"type": "independent"})
        sampler.seed(a.seed * 1_000_003 + done, lanes)
        rep = np.tile(dirs, (n, 1))
        ray = mi.Ray3f(mi.Point3f(*[np.full(lanes, eye[c], dtype=np.float32) for c in range(3)]),
                       mi.Vector3f(*[rep[:, c].astype(np.float32) for c in range(3)]))
        spec, _, _ = integrator.sample(scene, sampler, ray)
        rgb = np.stack([np.array(spec[c]) for c in range(3)], axis=-1)
        total += rgb.reshape(n, pixels, 3).sum(axis=0)
        done += n
        print(f"{done}/{a.spp} paths per pixel", flush=True)
    img = (total / a.spp).reshape(h, w, 3).astype(np.float32)
    mi.Bitmap(img).write(a.out)
    print(f"wrote {a.out}: {w}x{h}, mean {img.mean():.5f}")


if __name__ == "__main__":
    main()
