"""The real scene end to end: the Zanzibar orthomosaic and its OSM footprints, flown and planned.

Steps (each is also one `aoisearch` command, given in the README):

1. import the orthomosaic at ``--cell-m`` with the metal-roof HSV rule as the detector and the
   OSM building footprints as the truth, and score the rule against them;
2. fly each method over the map (same start), ``--steps`` actions (a battery), and record AoI
   coverage, imaged area and flown distance, plus the steps to 90 % AoI with the full budget;
3. write each method's ``.plan`` (WGS84 waypoints from the map's own EPSG:3857 grid) and draw the
   paths over the photo.

Run: ``.venv/bin/python scripts/real_scene.py [--data ../shared/data/ortho] [--out runs/zanzibar]``
Prints a Markdown table and writes ``summary.json`` and ``paths.png`` in ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from aoisearch.field.flightplan import plan_from_path, waypoint_warning, write_plan
from aoisearch.field.geo import altitude_for_footprint
from aoisearch.field.map_geo import GridGeoReference
from aoisearch.field.raster_picture import plot_paths_over_photo
from aoisearch.policies import make_policy
from aoisearch.scenario import import_geotiff, save_map
from aoisearch.scenario.footprints import with_polygon_truth
from aoisearch.scenario.imagery import METAL_ROOF_HSV_BOX
from aoisearch.scenario.types import map_georef
from aoisearch.sim import World, WorldConfig

REPO = Path(__file__).resolve().parents[1]
FOV_DEG = 53.13010235415598  # 2 atan(1/2): 10 m footprint from 10 m


def fly(aoi_map, method: str, steps: int, seed: int) -> dict:
    """One mission of ``steps`` actions; its path and metrics, and its steps to 90 % AoI."""
    world = World([aoi_map], 1, WorldConfig(budget_steps=steps))
    world.reset([seed])
    policy = make_policy(method)
    policy.reset(world)
    path, first90 = [world.pos[0].copy()], None
    while not world.done[0]:
        world.step(np.asarray(policy.act(world), dtype=np.int64).reshape(1))
        path.append(world.pos[0].copy())
        if first90 is None and world.aoi_coverage[0] >= 0.9:
            first90 = int(world.steps[0])
    return {
        "path": np.array(path),
        "aoi": float(world.aoi_coverage[0]),
        "imaged": float(world.imaged_area[0]),
        "flown": float(world.flown_coverage[0]),
        "steps_to_90": first90,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=REPO.parent / "shared/data/ortho")
    parser.add_argument("--out", type=Path, default=REPO / "runs/zanzibar")
    parser.add_argument("--cell-m", type=float, default=2.0)
    parser.add_argument("--steps", type=int, default=3000, help="battery of the drawn missions")
    parser.add_argument("--methods", default="adaptive,greedy,lawnmower,frontier,viewplan")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    photo = args.data / "zanzibar_village_oam.tif"
    aoi_map = import_geotiff(photo, cell_m=args.cell_m, hsv_box=METAL_ROOF_HSV_BOX)
    aoi_map = with_polygon_truth(aoi_map, args.data / "zanzibar_village_osm_buildings.geojson")
    args.out.mkdir(parents=True, exist_ok=True)
    save_map(args.out / "map.npz", aoi_map)
    scores = aoi_map.meta["detector"]["scores"]
    geo = GridGeoReference(map_georef(aoi_map.meta))  # type: ignore[arg-type]
    altitude = round(altitude_for_footprint(5 * geo.cell_m, FOV_DEG), 2)
    rows, paths = [], {}
    for method in args.methods.split(","):
        short = fly(aoi_map, method, args.steps, args.seed)
        full = fly(aoi_map, method, 18_000, args.seed)
        plan = plan_from_path(short["path"], geo, altitude, map_shape=aoi_map.shape)
        write_plan(args.out / f"{method}.plan", plan)
        rows.append(
            {
                "method": method,
                "aoi": short["aoi"],
                "imaged": short["imaged"],
                "flown": short["flown"],
                "waypoints": len(plan.waypoints),
                "km": plan.length_m() / 1000,
                "minutes": plan.flight_time_s() / 60,
                "steps_to_90": full["steps_to_90"],
                "too_many_items": waypoint_warning(plan) is not None,
            }
        )
        paths[f"{method}: AoI {short['aoi']:.0%}, imaged {short['imaged']:.0%}"] = short["path"]
    plot_paths_over_photo(
        photo,
        aoi_map,
        {k: paths[k] for k in list(paths)[:3]},
        args.out / "paths.png",
        title=f"Zanzibar, {aoi_map.height} x {aoi_map.width} cells of {args.cell_m:g} m, "
        f"{args.steps} steps; red: OSM buildings",
    )
    print(
        f"map {aoi_map.height} x {aoi_map.width} cells of {args.cell_m:g} m; roof rule "
        f"{METAL_ROOF_HSV_BOX}: precision {scores['precision']:.3f}, recall {scores['recall']:.3f}"
        f" ({int(scores['truth_cells'])} building cells)"
    )
    print(f"\n| method | AoI @ {args.steps} | imaged | flown | waypoints | km | min at 5 m/s | "
          "steps to 90 % AoI (18,000) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        to90 = "never" if r["steps_to_90"] is None else f"{r['steps_to_90']:,}"
        print(
            f"| {r['method']} | {r['aoi']:.3f} | {r['imaged']:.3f} | {r['flown']:.3f} | "
            f"{r['waypoints']} | {r['km']:.2f} | {r['minutes']:.1f} | {to90} |"
        )
    summary = {"scores": scores, "cell_m": args.cell_m, "steps": args.steps, "rows": rows}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
