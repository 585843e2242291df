"""The measured values behind the plant checks of tests/test_physics.py (which assert bounds on
them): arc under a small tension (gravity off), cantilever sag against Euler-Bernoulli, energy of
a released rod with and without damping. Prints one line per check.

    python benches/physics_checks.py
"""

import elastica as ea
import numpy as np

import continuum_nav as cn
from continuum_nav.physics import CosseratPlant, PlantParams
from continuum_nav.physics.rod import RobotSimulator, build_rod, geometry, stable_time_step
robot = cn.Robot.uniform(segments=1, length=0.1, tendon_offset=0.01, radius=0.012)
plant = CosseratPlant(robot, PlantParams(youngs_modulus=2e6, elements_per_segment=10, gravity=False, settle_time=0.0, damping=60.0, tension_gain=2e4, max_tension=5.0))
plant.controller.q_ref = np.array([-0.0008, 0.0004, 0.0004]); plant.advance(0.6)
q=plant.q_measured(); k,phi,s=robot.config(q)[0]; d=plant.rod.director_collection
th=np.arccos(d[2,:,-1]@d[2,:,0]); t3=d[2].T; turn=np.arccos(np.clip(np.einsum("ij,ij->i",t3[1:],t3[:-1]),-1,1)); kl=turn/plant.rod.rest_voronoi_lengths
tau=plant.tensions(); ei=2e6*np.pi*0.012**4/4
mom=np.linalg.norm(sum(tau[j]*0.01*np.array([np.cos(2*np.pi*j/3),np.sin(2*np.pi*j/3)]) for j in range(3)))
tip=plant.tips()[0]; tm=robot.tips(q)[0]
print("arc: theta_rod",th,"theta_model",k*s,"rel",abs(th-k*s)/th,"kappa spread",np.ptp(kl)/kl.mean(),"RW rel",abs(kl.mean()-mom/(ei+tau.sum()*1e-4))/kl.mean(),"tip rel", np.linalg.norm(tip-tm)/np.hypot(tip[0],tip[1]), "tensions", tau)
e_mod, rho, r, L = 1e7, 1100.0, 0.005, 0.1
geo = geometry([{"length": L, "tendon_offset": 0.003, "radius": r}], 0.0, 20)
rod = build_rod(geo, e_mod, 0.5, rho); dt = stable_time_step(geo, e_mod, rho, 0.5)
sim = RobotSimulator(); sim.append(rod)
sim.constrain(rod).using(ea.FixedConstraint, constrained_position_idx=(0, 1), constrained_director_idx=(0,))
sim.add_forcing_to(rod).using(ea.GravityForces, acc_gravity=np.array([-9.80665, 0.0, 0.0]))
sim.dampen(rod).using(ea.AnalyticalLinearDamper, uniform_damping_constant=150.0, time_step=dt); sim.finalize()
st=ea.PositionVerlet(); t=0.0
for _ in range(int(0.25/dt)): t=st.step(sim,t,dt)
w=rho*9.80665*np.pi*r**2; EI=e_mod*np.pi*r**4/4; ex=w*L**4/(8*EI); sag=-rod.position_collection[0,-1]
print("cantilever sag", sag, "EB", ex, "rel", (sag-ex)/ex)
for damping in (0.0, 8.0):
    p = CosseratPlant(robot, PlantParams(youngs_modulus=2e6, elements_per_segment=10, gravity=False, settle_time=0.0, damping=damping, tension_gain=0.0), q0=np.array([-0.004, 0.002, 0.002]))
    e=[p.energy()]
    for _ in range(25): p.advance(0.02); e.append(p.energy())
    e=np.array(e); print("damping", damping, "E0", e[0], "E(0.5s)/E0", e[-1]/e[0], "max dev", np.abs(e-e[0]).max()/e[0])
