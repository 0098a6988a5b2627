#!/usr/bin/env python3
"""HDRIs in a real client: bakes a sky with `skyscatter render --projection equirect` (RGB
mode and --luminance), lights a white diffuse sphere on a plane with each in Mitsuba 3
(scalar_rgb, the map as the only light) and checks what Mitsuba makes of it:

* the sun: the direction of the map's brightest light, as Mitsuba's envmap emitter places it
  (with the to_world below), equals the command line's within 1 degree;
* the shadow: seen from straight above, the shadow on the plane lies away from the sun, its
  centroid at the sun's azimuth + 180 degrees within 3 degrees;
* the colour: the lit sphere's r/g and b/g from the RGB-mode bake are within 0.1 of the
  --luminance bake's (neither cyan nor magenta).

skyscatter's world is z-up with azimuth 0 along +x and 90 along +y; Mitsuba's envmap is y-up
with the map's centre along +z and +x a quarter of the width left of it, so the emitter's
to_world takes envmap (x, y, z) to world (y, z, x).

Usage: hdri_check.py SKYSCATTER_BINARY WORK_DIR [--png DIR] [--size-scale K] [--picture PNG]
Prints its measured numbers; exits 1 with a message naming the failed check. --png saves
tone-mapped views of the top renders; --picture also renders the RGB-mode bake's scene from
the side, sky in view (the README's picture; ~1 minute).
"""
import argparse
import math
import os
import subprocess
import sys
import time

import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")

SUN_ZENITH = 50.0
SUN_AZIMUTH = 30.0
MAP_SIZE = "1024x512"

# Envmap (x, y, z) -> world (y, z, x): the map's centre (+z) looks along world +x, its up
# (+y) is world +z.
ENVMAP_TO_WORLD = mi.ScalarTransform4f(
    [[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]]
)


def bake(binary, out, extra, size_scale):
    cmd = [
        binary, "render", "--view", "ground-noon", "--projection", "equirect",
        "--sun-zenith", str(SUN_ZENITH), "--sun-azimuth", str(SUN_AZIMUTH),
        "--size", MAP_SIZE, "--size-scale", str(size_scale), "--out", out,
    ] + extra
    start = time.time()
    subprocess.run(cmd, check=True)
    return time.time() - start


def angles_of(d):
    """Zenith and azimuth (degrees) of a world direction."""
    d = np.asarray(d, dtype=float)
    d = d / np.linalg.norm(d)
    zenith = math.degrees(math.acos(max(-1.0, min(1.0, d[2]))))
    azimuth = math.degrees(math.atan2(d[1], d[0]))
    return zenith, azimuth


def direction(zenith, azimuth):
    z, a = math.radians(zenith), math.radians(azimuth)
    return np.array([math.sin(z) * math.cos(a), math.sin(z) * math.sin(a), math.cos(z)])


def envmap(path):
    return {"type": "envmap", "filename": path, "to_world": ENVMAP_TO_WORLD}


def sun_direction_in_mitsuba(path):
    """The radiance-weighted mean direction of the brightest directions Mitsuba's envmap
    emitter draws (importance sampling puts most samples on the sun)."""
    emitter = mi.load_dict(envmap(path))
    rng = np.random.default_rng(1)
    it = mi.Interaction3f()
    samples = []
    for u, v in rng.random((4000, 2)):
        ds, _ = emitter.sample_direction(it, mi.Point2f(u, v))
        si = mi.SurfaceInteraction3f()
        si.wi = -ds.d
        radiance = np.array(emitter.eval(si))
        samples.append((float(radiance.mean()), np.array(ds.d)))
    peak = max(s[0] for s in samples)
    bright = [(w, d) for w, d in samples if w > 0.1 * peak]
    mean = sum(w * d for w, d in bright)
    return mean / np.linalg.norm(mean), len(bright)


def scene(path, sensor):
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 3},
        "sensor": sensor,
        "sky": envmap(path),
        "sphere": {
            "type": "sphere", "center": [0, 0, 1], "radius": 1.0,
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.8, 0.8, 0.8]}},
        },
        "plane": {
            "type": "rectangle",
            "to_world": mi.ScalarTransform4f().scale([200, 200, 1]),
            "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}},
        },
    }


TOP_PIXELS = 128
TOP_HALF_WIDTH = 4.0


def top_sensor():
    """Orthographic, straight down onto [-4, 4]² of the plane."""
    return {
        "type": "orthographic",
        "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 10], target=[0, 0, 0], up=[0, 1, 0])
        @ mi.ScalarTransform4f().scale([TOP_HALF_WIDTH, TOP_HALF_WIDTH, 1]),
        "film": {"type": "hdrfilm", "width": TOP_PIXELS, "height": TOP_PIXELS,
                 "rfilter": {"type": "box"}},
        "sampler": {"type": "independent", "sample_count": 64},
    }


def pixel_world_xy(sensor):
    """World (x, y) on the plane of every pixel centre, from the sensor's own rays."""
    xy = np.zeros((TOP_PIXELS, TOP_PIXELS, 2))
    for row in range(TOP_PIXELS):
        for col in range(TOP_PIXELS):
            pos = mi.Point2f((col + 0.5) / TOP_PIXELS, (row + 0.5) / TOP_PIXELS)
            ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
            o, d = np.array(ray.o), np.array(ray.d)
            t = -o[2] / d[2]
            xy[row, col] = (o + t * d)[:2]
    return xy


def save_png(image, path, scale):
    """A tone-mapped sRGB PNG: exposure `scale`, clamped."""
    bitmap = mi.Bitmap(np.clip(image * scale, 0.0, 1.0).astype(np.float32))
    bitmap = bitmap.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, srgb_gamma=True)
    bitmap.write(path)


def picture(path, out):
    """The scene from the side, the sun ahead to the right (out of view), the sky behind,
    tone-mapped by x/(1+x) after scaling the lit plane to 0.25."""
    eye = 7.0 * direction(80.0, SUN_AZIMUTH + 180.0 + 50.0) + np.array([0.0, 0.0, 0.8])
    sensor = {
        "type": "perspective",
        "fov": 50,
        "to_world": mi.ScalarTransform4f().look_at(origin=eye.tolist(), target=[0, 0, 0.9], up=[0, 0, 1]),
        "film": {"type": "hdrfilm", "width": 480, "height": 270, "rfilter": {"type": "gaussian"}},
        "sampler": {"type": "independent", "sample_count": 256},
    }
    image = np.array(mi.render(mi.load_dict(scene(path, sensor))), dtype=float)[..., :3]
    luminance = image @ np.array([0.2126, 0.7152, 0.0722])
    lit = np.percentile(luminance[-60:, :], 75)
    x = image * (0.25 / lit)
    save_png(x / (1.0 + x), out, 1.0)


def analyse(path, png_dir, label):
    sun, n_bright = sun_direction_in_mitsuba(path)
    zenith, azimuth = angles_of(sun)
    sun_error = math.degrees(math.acos(min(1.0, float(np.dot(sun, direction(SUN_ZENITH, SUN_AZIMUTH))))))

    loaded = mi.load_dict(scene(path, top_sensor()))
    start = time.time()
    image = np.array(mi.render(loaded), dtype=float)[..., :3]
    seconds = time.time() - start
    xy = pixel_world_xy(loaded.sensors()[0])
    radius = np.hypot(xy[..., 0], xy[..., 1])
    luminance = image @ np.array([0.2126, 0.7152, 0.0722])
    plane = radius > 1.05
    lit_plane = np.median(luminance[plane])
    shadow = plane & (luminance < 0.5 * lit_plane)
    if shadow.sum() < 20:
        raise SystemExit(f"hdri check ({label}): no shadow found on the plane")
    centroid = xy[shadow].mean(axis=0)
    shadow_azimuth = math.degrees(math.atan2(centroid[1], centroid[0]))
    shadow_error = (shadow_azimuth - (SUN_AZIMUTH + 180.0) + 180.0) % 360.0 - 180.0
    sphere = radius < 0.8
    rgb = image[sphere].mean(axis=0)
    if png_dir:
        save_png(image, os.path.join(png_dir, f"top-{label}.png"), 0.18 / lit_plane)
    return {
        "sun": (zenith, azimuth, sun_error, n_bright),
        "shadow": (shadow_azimuth, shadow_error, int(shadow.sum())),
        "sphere": (rgb[0] / rgb[1], rgb[2] / rgb[1]),
        "seconds": seconds,
    }


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("binary")
    parser.add_argument("work")
    parser.add_argument("--png", help="directory for tone-mapped PNGs of the renders")
    parser.add_argument("--size-scale", default="0.5", help="table size scale of the bakes")
    parser.add_argument("--picture", help="PNG of the RGB-mode bake's scene seen from the side")
    args = parser.parse_args()
    os.makedirs(args.work, exist_ok=True)
    if args.png:
        os.makedirs(args.png, exist_ok=True)
    results = {}
    failures = []
    for label, extra in [("rgb", []), ("luminance", ["--luminance"])]:
        path = os.path.join(args.work, f"sky-{label}.exr")
        bake_seconds = bake(args.binary, path, extra, args.size_scale)
        r = analyse(path, args.png, label)
        results[label] = r
        zenith, azimuth, sun_error, n_bright = r["sun"]
        shadow_azimuth, shadow_error, shadow_pixels = r["shadow"]
        print(
            f"{label}: bake {bake_seconds:.1f} s, Mitsuba {r['seconds']:.1f} s; sun in Mitsuba at "
            f"zenith {zenith:.2f} azimuth {azimuth:.2f} deg (asked {SUN_ZENITH}, {SUN_AZIMUTH}; "
            f"{sun_error:.3f} deg off, {n_bright} bright samples); shadow centroid at azimuth "
            f"{shadow_azimuth:.2f} deg ({shadow_error:+.2f} from the anti-solar azimuth, "
            f"{shadow_pixels} pixels); lit sphere r/g {r['sphere'][0]:.3f} b/g {r['sphere'][1]:.3f}"
        )
        if sun_error > 1.0:
            failures.append(f"{label}: Mitsuba puts the sun {sun_error:.2f} deg from the asked direction")
        if abs(shadow_error) > 3.0:
            failures.append(f"{label}: the shadow lies {shadow_error:+.1f} deg from the anti-solar azimuth")
    if args.picture:
        picture(os.path.join(args.work, "sky-rgb.exr"), args.picture)
    rg = results["rgb"]["sphere"][0] - results["luminance"]["sphere"][0]
    bg = results["rgb"]["sphere"][1] - results["luminance"]["sphere"][1]
    print(f"lit sphere, RGB mode minus --luminance: r/g {rg:+.3f}, b/g {bg:+.3f} (limit 0.1)")
    if abs(rg) > 0.1 or abs(bg) > 0.1:
        failures.append(f"the RGB-mode sphere's colour differs from --luminance's: r/g {rg:+.3f}, b/g {bg:+.3f}")
    if failures:
        print("HDRI check FAILED: " + "; ".join(failures))
        sys.exit(1)
    print("HDRI check passed")


if __name__ == "__main__":
    main()
