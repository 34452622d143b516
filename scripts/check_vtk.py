"""Load a run folder's ParaView series in a real ParaView and check them.

    pvpython scripts/check_vtk.py RUN_DIR

For every snapshot of particles.pvd, contacts.pvd and boundary.pvd: the number of cells
(particles = particles in summary.json, contacts > 0, boundary = walls + membrane sides +
masks) and the fields arcdem writes (docs/outputs.md). Prints a line per series and exits
with status 1 on the first mismatch.
"""
import json
import os
import sys

from paraview import servermanager
from paraview.simple import PVDReader, UpdatePipeline

FIELDS = {
    "particles": ["id", "size_class", "orientation_deg", "rotation_deg", "velocity_m_s",
                  "angular_velocity_rad_s", "contacts", "mean_stress_kpa",
                  "deviator_stress_kpa", "stress_kpa"],
    "contacts": ["contact_point_mm", "normal", "normal_force_n_per_m",
                 "tangential_force_n_per_m", "force_n_per_m", "sliding"],
    "boundary": ["kind", "index"],
}


def main(run):
    summary = json.load(open(os.path.join(run, "summary.json")))
    particles = summary["particles"]
    masks = len(summary.get("masks", {}))
    sides = 2 if summary["boundary"] == "flexible" else 0
    walls = 2 if sides else 4
    ok = True
    for series, fields in FIELDS.items():
        reader = PVDReader(FileName=os.path.join(run, series + ".pvd"))
        times = list(reader.TimestepValues) if reader.TimestepValues else [0.0]
        for t in times:
            UpdatePipeline(time=t, proxy=reader)
            data = servermanager.Fetch(reader)
            cells = data.GetNumberOfCells()
            names = [data.GetCellData().GetArrayName(i)
                     for i in range(data.GetCellData().GetNumberOfArrays())]
            missing = [f for f in fields if f not in names]
            want = {"particles": particles, "boundary": walls + sides + masks}.get(series)
            bad = missing or (want is not None and cells != want) or cells == 0
            print(f"{series:9s} ε1 = {t:6.3f} %: {cells:6d} cells, {len(names)} fields"
                  + (f"  MISMATCH (want {want} cells, missing {missing})" if bad else ""))
            ok = ok and not bad
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main(sys.argv[1])
