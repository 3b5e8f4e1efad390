#!/usr/bin/env python3
"""A transfer-function table for `[vessel] rao` (crates/ahc-heave/src/rao.rs), from a BEM code.

Solves a box barge with capytaine (the Python registry's BEM solver; `pip install capytaine`) and
writes its heave, roll and pitch response amplitude operators per metre of wave amplitude, in
this project's conventions, as the CSV `ahc_heave::rao::RaoTable` reads:

    python3 scripts/vessel-rao-table.py config/vessels/box-90-bem.csv
    python3 scripts/vessel-rao-table.py --check   # the moduli vessel.rs's BEM test holds

`--check` prints, instead of the table, the heave and pitch response per metre of wave amplitude
at the frequencies that `crates/ahc-heave/src/vessel.rs::the_box_barge_is_near_its_bem_solution`
holds: heave in head and beam seas, pitch over the wave slope k in head seas.

Not part of the build: about ten seconds. Frequencies 0.2-1.4 rad/s: above 1.5 rad/s this box
has irregular frequencies (a flaw of the method, not of the hull), and the table's response is 0
above its last row (JONSWAP Hs 1 m Tp 8 s has 1 % of its energy there). The box is 90 x 20 x 6 m (block coefficient
1), its centre of mass at half draught, its hydrostatic stiffness from the mesh. A potential-flow
code has no viscous roll damping, so the roll resonance would be unbounded: the script adds a
linear roll damping of `ROLL_DAMPING_RATIO` of critical, as the closed form's hull file does.

Conventions (the Rust module's doc): capytaine writes phasors against e^{-i w t} and this
project against e^{+i w t}, so each phase changes sign; capytaine's `wave_direction` is where the
waves travel, from +x, which is `[vessel] wave_heading_deg` in radians (180 head seas: waves
travelling aft; 90: from starboard, travelling to port). Roll about +x (port up) and pitch about
+y (bow down) are capytaine's own rotations about the waterline origin, the ship frame's.
"""
import logging
import sys

import capytaine as cpt
import numpy as np
import xarray as xr

logging.getLogger("capytaine").setLevel(logging.WARNING)

L, B, T = 90.0, 20.0, 6.0
ROLL_DAMPING_RATIO = 0.1
OMEGA = np.round(np.arange(0.2, 1.401, 0.05), 3)  # rad/s
HEADINGS_DEG = [90.0, 105.0, 120.0, 135.0, 150.0, 165.0, 180.0]

mesh = cpt.mesh_parallelepiped(
    size=(L, B, T), center=(0, 0, -T / 2), resolution=(30, 8, 3), missing_sides={"top"}
)
body = cpt.FloatingBody(
    mesh=mesh,
    dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)),
    center_of_mass=(0, 0, -T / 2),
    name="box",
)
body.inertia_matrix = body.compute_rigid_body_inertia()
body.hydrostatic_stiffness = body.compute_hydrostatic_stiffness()

problems = xr.Dataset(
    coords={
        "omega": OMEGA,
        "wave_direction": np.radians(HEADINGS_DEG),
        "radiating_dof": list(body.dofs),
        "water_depth": [np.inf],
    }
)
data = cpt.BEMSolver().fill_dataset(problems, body)

# Linear roll damping: 2 zeta sqrt(C44 (I44 + A44)), the added inertia at the roll resonance's
# neighbourhood (its smallest-frequency value would do as well: it varies little for a box).
c44 = float(body.hydrostatic_stiffness.sel(influenced_dof="Roll", radiating_dof="Roll"))
i44 = float(body.inertia_matrix.sel(influenced_dof="Roll", radiating_dof="Roll"))
a44 = float(
    data.added_mass.sel(influenced_dof="Roll", radiating_dof="Roll").interp(omega=0.6)
)
dissipation = xr.zeros_like(body.hydrostatic_stiffness)
dissipation.loc[dict(influenced_dof="Roll", radiating_dof="Roll")] = (
    2.0 * ROLL_DAMPING_RATIO * np.sqrt(c44 * (i44 + a44))
)
rao = cpt.post_pro.rao(data, dissipation=dissipation)
# The roll natural period, for the hull file beside the table.
roll_period_s = 2.0 * np.pi * np.sqrt((i44 + a44) / c44)

if sys.argv[1:] == ["--check"]:
    print("omega   head heave   head pitch/k   beam heave")
    for w in [0.4, 0.6, 0.8, 0.9, 1.0, 1.2]:
        def mod(h, dof):
            return float(abs(rao.sel(omega=w, wave_direction=np.radians(h), radiating_dof=dof)))
        k = w * w / 9.81
        print(f"{w:5.2f}   {mod(180.0, 'Heave'):10.3f}   {mod(180.0, 'Pitch') / k:12.3f}"
              f"   {mod(90.0, 'Heave'):10.3f}")
    sys.exit(0)

out = open(sys.argv[1], "w")
_print = print


def print(*a):
    _print(*a, file=out)


print(f"# box barge {L:g} x {B:g} x {T:g} m, capytaine {cpt.__version__} "
      f"({mesh.nb_faces} panels), roll damping {ROLL_DAMPING_RATIO} of critical, "
      f"roll period {roll_period_s:.2f} s;")
print("# scripts/vessel-rao-table.py wrote it. Per metre of wave amplitude; phase: lead over")
print("# the wave elevation at the origin, response = |H| a cos(w t + e + phase).")
print("omega_rad_s,heading_deg,heave_amp_m_per_m,heave_phase_deg,roll_amp_deg_per_m,"
      "roll_phase_deg,pitch_amp_deg_per_m,pitch_phase_deg")
for h in HEADINGS_DEG:
    for w in OMEGA:
        at = rao.sel(omega=w, wave_direction=np.radians(h)).squeeze()

        def field(dof, k):
            z = complex(np.conj(at.sel(radiating_dof=dof).values))
            return f"{abs(z) * k:.6g},{np.degrees(np.angle(z)):.4f}"

        deg = np.degrees(1.0)
        print(f"{w:g},{h:g},{field('Heave', 1.0)},{field('Roll', deg)},{field('Pitch', deg)}")
out.close()
_print(f"{sys.argv[1]}: {len(HEADINGS_DEG) * len(OMEGA)} rows; roll period {roll_period_s:.2f} s")
