"""The bench's dam break in PySPH (`cargo xtask bench peers`; pysph 1.0b2 from PyPI).

The scene of the project's own `cases/dam-break` as `cargo xtask bench` runs it: a
water column a x 2a (a = 0.05715 m) at a/dx = 100 (20,000 fluid particles) in a tank
15a x 3a, Wendland C2 at h = sqrt(2) dx, the Tait EOS with gamma = 7 and c0 = 15 m/s,
nu = 5e-4 m^2/s and no artificial viscosity, gravity 9.81 m/s^2, from t = 0 at the
project's own mean time step (passed in). PySPH's classical WCSPH scheme (Gomez-Gesteira
et al. 2010) with its dummy wall particles, three layers deep (the support is 2.83 dx),
on the floor and both side walls, and its predictor-corrector (two evaluations of the
right-hand side per step). Prints one JSON line.

usage: python pysph_dam_break.py DT END [PySPH options, e.g. --openmp]
"""

import json
import sys
import time

import numpy as np
from pysph.base.kernels import WendlandQuintic
from pysph.base.nnps import LinkedListNNPS
from pysph.base.utils import get_particle_array
from pysph.solver.application import Application
from pysph.sph.integrator import PECIntegrator
from pysph.sph.scheme import WCSPHScheme

A = 0.05715  # m: column width
CELLS = 100  # a / dx
DX = A / CELLS
HDX = np.sqrt(2.0)
H = HDX * DX
LENGTH, HEIGHT = 15 * A, 3 * A
RHO0, C0, GAMMA, NU = 1000.0, 15.0, 7.0, 5e-4
LAYERS = 3
DT, END = float(sys.argv[1]), float(sys.argv[2])


def lattice(xs, ys):
    x, y = np.meshgrid(xs, ys)
    return x.ravel(), y.ravel()


class DamBreak(Application):
    def create_particles(self):
        xf, yf = lattice((np.arange(CELLS) + 0.5) * DX, (np.arange(2 * CELLS) + 0.5) * DX)
        cells_long, cells_high = int(round(LENGTH / DX)), int(round(HEIGHT / DX))
        x, y = lattice((np.arange(-LAYERS, cells_long + LAYERS) + 0.5) * DX, (np.arange(-LAYERS, cells_high) + 0.5) * DX)
        wall = (x < 0) | (x > LENGTH) | (y < 0)
        mass = RHO0 * DX * DX
        fluid = get_particle_array(name="fluid", x=xf, y=yf, h=H, m=mass, rho=RHO0)
        boundary = get_particle_array(name="boundary", x=x[wall], y=y[wall], h=H, m=mass, rho=RHO0)
        self.scheme.setup_properties([fluid, boundary])
        return [fluid, boundary]

    def create_scheme(self):
        return WCSPHScheme(
            ["fluid"], ["boundary"], dim=2, rho0=RHO0, c0=C0, h0=H, hdx=HDX, gamma=GAMMA,
            gy=-9.81, alpha=0.0, beta=0.0, nu=NU, hg_correction=True, update_h=False,
        )

    def configure_scheme(self):
        self.scheme.configure_solver(
            kernel=WendlandQuintic(dim=2), integrator_cls=PECIntegrator, tf=END, dt=DT,
            adaptive_timestep=False, pfreq=10**9,
        )


def neighbours_per_fluid(particles):
    """Neighbours of a fluid particle within the support (self excluded), at the end
    of the run (the column has barely moved by 0.02 s)."""
    nnps = LinkedListNNPS(dim=2, particles=particles, radius_scale=2.0)
    from cyarray.carray import UIntArray

    found = UIntArray()
    fluid = particles[0]
    xf, yf = fluid.x, fluid.y
    total = 0
    for src, source in enumerate(particles):
        xs, ys = source.x, source.y
        for i in range(fluid.get_number_of_particles()):
            nnps.get_nearest_particles(src, 0, i, found)
            j = found.get_npy_array()
            r2 = (xs[j] - xf[i]) ** 2 + (ys[j] - yf[i]) ** 2
            total += int(np.count_nonzero((r2 < (2 * H) ** 2) & (r2 > 0)))
    return total / fluid.get_number_of_particles()


app = DamBreak()
app.setup(sys.argv[3:])
started = time.perf_counter()
app.solver.solve(False)
wall = time.perf_counter() - started
fluid, boundary = app.particles
print(json.dumps({
    "code": "PySPH 1.0b2", "fluid": fluid.get_number_of_particles(), "walls": boundary.get_number_of_particles(),
    "steps": app.solver.count, "wall_seconds": wall, "evaluations_per_step": 2,
    "front_m": float(fluid.x.max()), "max_speed": float(np.sqrt(fluid.u**2 + fluid.v**2).max()),
    "neighbours_per_fluid": neighbours_per_fluid(app.particles),
    "method": "WCSPH (Gomez-Gesteira et al. 2010), dummy walls 3 layers, predictor-corrector",
    "kernel": "Wendland C2, support 2.83 dx",
}))
