# -*- coding: utf-8 -*-
# Reference run of the sweep benchmark case in Yade-DEM (2023.02a), written for
# this project (see docs/benchmarks.md). Run with
#
#   OMP_NUM_THREADS=1 yade -n -x bench/yade/shear.py --n 1000 --dt 1.6e-5 --out y.json
#
# Units: a = eta = gammadot = 1 (as sim-core's internal units, params.rs), so
# that the density is rho = St, the Young modulus is E/(eta gammadot), and the
# time step passes through unchanged. Yade's conventions are mapped here:
#   - Ip2_FrictMat_FrictMat_LubricationPhys: kn = E * 2 r1 r2/(r1+r2), ks = poisson * kn,
#     nu = (3/2) pi eta a^2, asperity spring keps * kn: same as sim-core with
#     poisson = ks_over_kn = 0.3, keps = 1.
#   - asperity contact at film gap u < 2 * eps * a  ->  eps_yade = roughness / 2.
#   - neighbour set: created at centre distance < f (r1+r2), dropped at gap > MaxDist * a;
#     f = 1 + cutoff/2 and MaxDist = cutoff reproduce sim-core's gap cutoff (lub_cutoff).
#   - stresses from Law2_ScGeom_ImplicitLubricationPhys.getTotalStresses() (tension
#     positive, so P = -sigma_yy); utils.getStress() has the opposite sign for this law
#     (checked once at the end and reported as sign_check).
# Boundary: fully periodic Lees-Edwards cell (O.cell.velGrad), imposed volume,
# or with --iv imposed pressure P* = eta gammadot / I_v: after the compression (to
# --phi, default sweep's 0.9 phi_m/(1 + sqrt(I_v)), Eqs. 13 and 15) and --warm-steps of
# shear, a PyRunner every --servo-every steps sets O.cell.velGrad[1,1] = -gammadot k
# with sweep's servo law (sim-core/src/boundary.rs; gains as sim-core/src/params.rs):
#   dL_y/dt = -gammadot L_y k,  k = G e + G_I int e dgamma,  e = max((P* - Pbar)/P*, -4),
# Pbar the exponential moving average of P = -sigma_yy over a strain --servo-filter,
# the integral accumulated only while |e| < 0.2 and capped at 0.02/G_I. Then a
# transient and an averaging window, sampled every --sample-strain (phi, P, mu, the
# series in the JSON); imposed-pressure comparison (docs/benchmarks.md, "Imposed
# pressure against Yade"), seeds 1, 2, 3, --cutoff 1.2 at --iv 0.1:
#
#   OMP_NUM_THREADS=1 nice -n 10 yade -j1 -n -x bench/yade/shear.py --n 500 --mu-m 0.5 \
#       --iv 0.01 --cutoff 1.0 --dt 1.6e-5 --gst 0.8 --warm-steps 2000 --timed-steps 500 \
#       --transient 3 --average 7 --seed 1 --out yade_iv1e-2_s1.json 2>&1 | head -c 5000000 > log
#
# (about 9 minutes each at N = 500 on one core; the log is a few kB, flipCell's
# deprecation warning once per flip, a line of the series every --print-strain).
import sys, os, json, math, time, random, argparse

ap = argparse.ArgumentParser(prog="shear.py")
ap.add_argument("--n", type=int, default=1000, help="number of spheres")
ap.add_argument("--phi", type=float, default=None, help="imposed solid fraction [0.5]; with --iv the compression target [Eq. 15 guess]")
ap.add_argument("--iv", type=float, default=0.0, help="> 0: imposed pressure P = eta gammadot / iv (servo on the cell height)")
ap.add_argument("--servo-gain", type=float, default=0.1, help="G, per unit strain (sweep's servo_gain)")
ap.add_argument("--servo-integral", type=float, default=0.05, help="G_I, per unit strain squared (sweep's servo_integral)")
ap.add_argument("--servo-filter", type=float, default=0.05, help="strain of the moving average of P (sweep's servo_filter_strain)")
ap.add_argument("--servo-every", type=int, default=10, help="steps between servo updates")
ap.add_argument("--print-strain", type=float, default=0.25, help="strain between printed lines of the series (--iv)")
ap.add_argument("--mu-m", type=float, default=0.4, help="contact friction coefficient")
ap.add_argument("--roughness", type=float, default=0.02, help="sweep's roughness: contact below film gap roughness*a")
ap.add_argument("--e-over-eta-gd", type=float, default=1e6, help="E/(eta gammadot); kn = E a")
ap.add_argument("--stokes", type=float, default=1e-2, help="St = rho a^2 gammadot / eta")
ap.add_argument("--ks-over-kn", type=float, default=0.3)
ap.add_argument("--keps", type=float, default=1.0)
ap.add_argument("--poly", type=float, default=0.05, help="relative std of the Gaussian radius distribution (clipped at 3 sigma)")
ap.add_argument("--cutoff", type=float, default=1.0, help="lubrication gap cutoff, units of a")
ap.add_argument("--verlet", type=float, default=0.15, help="collider sweep distance, units of a")
ap.add_argument("--theta", type=float, default=1.0)
ap.add_argument("--dt", type=float, required=True, help="fixed time step, units of 1/gammadot (take sweep's); with --gst the step of the compression only")
ap.add_argument("--gst", type=float, default=0.0, help="if > 0: shear with Yade's GlobalStiffnessTimeStepper at this timestepSafetyCoefficient (Yade's default 0.8) instead of the fixed --dt")
ap.add_argument("--compress-rate", type=float, default=5.0, help="compression strain rate to reach phi, units of gammadot")
ap.add_argument("--phi0", type=float, default=0.25, help="solid fraction of the random initial cloud")
ap.add_argument("--warm-steps", type=int, default=500, help="shear steps before the timed window")
ap.add_argument("--timed-steps", type=int, default=2000, help="steps of the timed window")
ap.add_argument("--rounds", type=int, default=1, help="timed windows (the fastest is the headline figure)")
ap.add_argument("--handshake", default="", help="directory: write 'ready' after the warm-up, then before round r wait for 'go_r' and after it write 'done_r' (interleaved with another code on the same core)")
ap.add_argument("--transient", type=float, default=0.0, help="strain sheared (untimed, unsampled) after the timed window before averaging")
ap.add_argument("--average", type=float, default=0.0, help="strain of the averaging window (0: throughput only)")
ap.add_argument("--sample-strain", type=float, default=0.01)
ap.add_argument("--blocks", type=int, default=10, help="blocks for the standard errors")
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--out", default="", help="JSON output path (also printed)")
args = ap.parse_args(sys.argv[1:])
if args.iv < 0 or args.iv > 100:
	raise SystemExit("shear.py: --iv = %g out of range: 0 (imposed volume) or in (0, 100]" % args.iv)
if args.phi is None:
	if args.iv > 0:
		# sim-core's Params::compression_target: 90 % of the Eqs. 13 and 15 guess (the
		# servo then compresses at up to G = 0.1 per unit strain). Shearing Yade's packing
		# straight from the full guess (phi 0.52 at I_v = 1e-2, mu_m = 0.5) fails: the law
		# prints "minimal sub-step reached" without end.
		phi_m = 0.6301 - 0.0794 * (1.0 - math.exp(-args.mu_m / 0.4032))
		args.phi = min(0.58, max(0.05, 0.9 * phi_m / (1.0 + math.sqrt(args.iv))))
	else:
		args.phi = 0.5
if not 0.05 <= args.phi <= 0.64:
	raise SystemExit("shear.py: --phi = %g out of range [0.05, 0.64]" % args.phi)

t_start = time.time()


def yade_version():
	try:
		import yade.config
		return str(yade.config.version)
	except Exception:
		return "?"


rng = random.Random(args.seed)
a = 1.0
eta = 1.0
gd = 1.0
rho = args.stokes * eta / (a * a * gd)
E = args.e_over_eta_gd * eta * gd  # kn = E * a  (stress unit eta*gd, length unit a)
eps_yade = 0.5 * args.roughness
f_detect = 1.0 + 0.5 * args.cutoff

# --- radii and a random cloud in a tall periodic box (own random sequential addition)
r = [1.0 + args.poly * max(-3.0, min(3.0, rng.gauss(0.0, 1.0))) for _ in range(args.n)]
m = sum(r) / len(r)
r = [x / m for x in r]
vs = sum(4.0 / 3.0 * math.pi * x**3 for x in r)
L = (vs / args.phi)**(1.0 / 3.0)  # final cubic cell
H0 = L * args.phi / args.phi0  # initial height (y), same x, z
GAP0 = 0.05  # minimum initial surface gap (a)
cs = 2.0 * max(r) + GAP0 + 1e-9
nx, ny, nz = int(L // cs), int(H0 // cs), int(L // cs)
grid = {}
pos = []
order = sorted(range(args.n), key=lambda k: -r[k])
placed_r = [0.0] * args.n  # radius of pos[j]


def cell_of(p):
	return (int(p[0] / L * nx) % nx, int(p[1] / H0 * ny) % ny, int(p[2] / L * nz) % nz)


def free(p, ri):
	c = cell_of(p)
	for dx in (-1, 0, 1):
		for dy in (-1, 0, 1):
			for dz in (-1, 0, 1):
				for j in grid.get(((c[0] + dx) % nx, (c[1] + dy) % ny, (c[2] + dz) % nz), ()):
					q = pos[j]
					d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]]
					d[0] -= L * round(d[0] / L)
					d[1] -= H0 * round(d[1] / H0)
					d[2] -= L * round(d[2] / L)
					if d[0]**2 + d[1]**2 + d[2]**2 < (ri + placed_r[j] + GAP0)**2:
						return False
	return True


for k in order:
	for attempt in range(100000):
		p = (rng.random() * L, rng.random() * H0, rng.random() * L)
		if free(p, r[k]):
			break
	else:
		raise SystemExit("could not place sphere %d" % k)
	grid.setdefault(cell_of(p), []).append(len(pos))
	pos.append(p)
	placed_r[len(pos) - 1] = r[k]
r = placed_r

# --- scene
O.periodic = True
O.cell.hSize = Matrix3(L, 0, 0, 0, H0, 0, 0, 0, L)
mat = O.materials.append(FrictMat(young=E, poisson=args.ks_over_kn, density=rho, frictionAngle=math.atan(args.mu_m)))
O.bodies.append([sphere(Vector3(*p), ri, material=mat) for p, ri in zip(pos, r)])

law = Law2_ScGeom_ImplicitLubricationPhys(
        activateTangencialLubrication=True,
        activateTwistLubrication=True,
        activateRollLubrication=True,
        resolution=0,
        theta=args.theta,
        MaxDist=args.cutoff,
        label="law"
)
O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=f_detect)], verletDist=-args.verlet, allowBiggerThanPeriod=False),
        InteractionLoop(
                [Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=f_detect)],
                [Ip2_FrictMat_FrictMat_LubricationPhys(eta=eta, eps=eps_yade, keps=args.keps)],
                [law],
        ),
        NewtonIntegrator(damping=0.0),
]
O.dt = args.dt

# --- compression to phi (fixed dt, cell height shrinks at the given rate)
O.cell.velGrad = Matrix3(0, 0, 0, 0, -args.compress_rate, 0, 0, 0, 0)
steps_compress = 0
target_h = L
while O.cell.hSize[1, 1] > target_h * (1.0 + args.compress_rate * args.dt):
	n_est = int(math.log(O.cell.hSize[1, 1] / target_h) / (args.compress_rate * args.dt))
	n_run = max(1, min(2000, n_est))
	O.run(n_run, True)
	steps_compress += n_run
# last bit: exact height by one step at the needed rate
rate_last = math.log(O.cell.hSize[1, 1] / target_h) / args.dt
O.cell.velGrad = Matrix3(0, 0, 0, 0, -rate_last, 0, 0, 0, 0)
O.run(1, True)
steps_compress += 1
O.cell.velGrad = Matrix3(0, gd, 0, 0, 0, 0, 0, 0, 0)
O.cell.trsf = Matrix3.Identity
t_shear0 = O.time
if args.gst > 0:
	# Yade's own automatic step (defaults but the safety): dt from the summed stiffness per body.
	O.engines = O.engines[:-1] + [GlobalStiffnessTimeStepper(active=True, timestepSafetyCoefficient=args.gst, defaultDt=args.dt), O.engines[-1]]
phi_now = vs / O.cell.volume
t_prepared = time.time()
print("PREPARED phi %.4f after %d compression steps, %.0f s" % (phi_now, steps_compress, t_prepared - t_start))
sys.stdout.flush()


def flip_if_needed():
	if abs(O.cell.hSize[0, 1] / O.cell.hSize[1, 1]) > 0.5:
		flipCell()


def stresses():
	nc, sc, nl, sl = law.getTotalStresses()[:4]
	return nc, sc, nl, sl


# --- warm-up, then timed window (sampling engine off; flips every 1000 steps)
def run_chunks(nsteps, chunk=1000):
	done = 0
	while done < nsteps:
		k = min(chunk, nsteps - done)
		O.run(k, True)
		flip_if_needed()
		done += k


run_chunks(args.warm_steps)
print("WARM %d steps, strain %.3f, dt %.3e, %.0f s" % (args.warm_steps, (O.time - t_shear0) * gd, O.dt, time.time() - t_start))
sys.stdout.flush()

# --- imposed pressure: the servo on L_y (header), from here on
p_target = eta * gd / args.iv if args.iv > 0 else 0.0
servo_st = {"p_filtered": None, "integral": 0.0, "t": O.time, "k": 0.0, "updates": 0}


def servo():
	nc, sc, nl, sl = stresses()
	p_now = -(nc + sc + nl + sl)[1, 1]
	dg = (O.time - servo_st["t"]) * gd
	servo_st["t"] = O.time
	if servo_st["p_filtered"] is None:
		servo_st["p_filtered"] = p_now
	pf = servo_st["p_filtered"] + min(dg / args.servo_filter, 1.0) * (p_now - servo_st["p_filtered"])
	servo_st["p_filtered"] = pf
	e = max((p_target - pf) / p_target, -4.0)
	if abs(e) < 0.2 and args.servo_integral > 0:
		cap = 0.02 / args.servo_integral
		servo_st["integral"] = max(-cap, min(cap, servo_st["integral"] + e * dg))
	k = args.servo_gain * e + args.servo_integral * servo_st["integral"]
	# as sweep: L_y never changes by more than 1 % per step
	k = max(-0.01 / O.dt, min(0.01 / O.dt, k))
	vg = O.cell.velGrad
	vg[1, 1] = -k * gd
	O.cell.velGrad = vg
	servo_st["k"] = k
	servo_st["updates"] += 1


servo_t0 = O.time  # shear strain before the servo starts
if args.iv > 0:
	O.engines = O.engines + [PyRunner(command="servo()", iterPeriod=args.servo_every, label="servo_runner")]
n_inter = len([i for i in O.interactions if i.isReal])


def touch(name):
	if args.handshake:
		with open(os.path.join(args.handshake, name), "w") as fh:
			fh.write("%f\n" % time.time())


def wait_for(name):
	if args.handshake:
		while not os.path.exists(os.path.join(args.handshake, name)):
			time.sleep(0.1)


touch("ready")
rounds = []
for r in range(max(1, args.rounds)):
	wait_for("go_%d" % r)
	c0, w0, t0 = time.process_time(), time.time(), O.time
	run_chunks(args.timed_steps)
	rounds.append({"cpu_s": time.process_time() - c0, "wall_s": time.time() - w0, "strain": (O.time - t0) * gd})
	# Microstructure at the end of the round (outside the timed window): a
	# code's cost per step depends on how many pairs are in asperity contact.
	rounds[-1]["asperity_contacts_per_particle"] = 2.0 * len([i for i in O.interactions if i.isReal and i.phys.contact]) / args.n
	# Yade's loop also walks the potential (not real) interactions the collider keeps.
	rounds[-1]["interactions_real"] = len([i for i in O.interactions if i.isReal])
	rounds[-1]["interactions_all"] = len(O.interactions)
	touch("done_%d" % r)
best = min(rounds, key=lambda x: x["cpu_s"])
cpu, wall = best["cpu_s"], best["wall_s"]
n_inter_end = len([i for i in O.interactions if i.isReal])
contacts = len([i for i in O.interactions if i.isReal and i.phys.contact])
out = {
        "code": "yade " + yade_version(),
        "n": args.n,
        "seed": args.seed,
        "phi_imposed": phi_now,
        "cell": [O.cell.hSize[0, 0], O.cell.hSize[1, 1], O.cell.hSize[2, 2]],
        "dt": O.dt,
        "yade_eps": eps_yade,
        "yade_young": E,
        "yade_density": rho,
        "max_dist": args.cutoff,
        "interaction_detection_factor": f_detect,
        "prepare_steps": steps_compress,
        "prepare_wall_s": t_prepared - t_start,
        "timed_steps": args.timed_steps,
        "interactions": [n_inter, n_inter_end],
        "asperity_contacts_per_particle": 2.0 * contacts / args.n,
        "rounds": rounds,
        "rounds_particle_steps_per_cpu_s": [args.n * args.timed_steps / x["cpu_s"] for x in rounds],
        "cpu_s": cpu,
        "wall_s": wall,
        "particle_steps_per_cpu_s": args.n * args.timed_steps / cpu,
        "particle_steps_per_wall_s": args.n * args.timed_steps / wall,
        "gst_safety": args.gst,
        "mean_dt_timed": best["strain"] / (args.timed_steps * gd),
        "steps_per_strain": args.timed_steps / best["strain"],
        "wall_s_per_strain": wall / best["strain"],
        "cpu_s_per_strain": cpu / best["strain"],
}


def dump():
	txt = json.dumps(out, indent=2)
	if args.out:
		with open(args.out, "w") as fh:
			fh.write(txt + "\n")
	return txt


dump()

# --- blocked averages of a sampled series (args.blocks equal blocks, the tail dropped)
def blocks(xs, nb):
	k = len(xs) // nb
	return [sum(xs[i * k:(i + 1) * k]) / k for i in range(nb)]


def est(xs):
	nb = args.blocks
	b = blocks(xs, nb)
	mean = sum(xs[:nb * (len(xs) // nb)]) / (nb * (len(xs) // nb))
	var = sum((x - mean)**2 for x in b) / (nb - 1)
	return {"mean": mean, "sem": math.sqrt(var / nb)}


def ratio(xs, ys):
	# ratio of the means, blocked standard error by the delta method
	nb = args.blocks
	bx, by = blocks(xs, nb), blocks(ys, nb)
	R = sum(bx) / sum(by)
	d = [x - R * y for x, y in zip(bx, by)]
	my = sum(by) / nb
	var = sum(v * v for v in d) / (nb - 1)
	return {"mean": R, "sem": math.sqrt(var / nb) / abs(my)}


# --- imposed pressure: transient then averaging window, one sampled series
if args.iv > 0 and args.average > 0:
	t0, it0 = O.time, O.iter
	series = []  # [strain since the servo started, phi, P, P filtered, mu, mu_c, mu_l, tau]
	w1 = time.time()
	next_print = 0.0
	total = args.transient + args.average
	while (O.time - t0) * gd < total:
		O.run(max(1, int(round(args.sample_strain / (O.dt * gd)))), True)
		flip_if_needed()
		nc, sc, nl, sl = stresses()
		tot = nc + sc + nl + sl
		P = -tot[1, 1]
		g = (O.time - t0) * gd
		series.append([g, vs / O.cell.volume, P, servo_st["p_filtered"], tot[0, 1] / P, (nc + sc)[0, 1] / P, (nl + sl)[0, 1] / P, tot[0, 1], (nc + sc)[0, 1], (nl + sl)[0, 1]])
		if g >= next_print:
			print("SERIES strain %.3f phi %.4f P %.2f Pbar %.2f (P* %.2f) mu %.4f mu_c %.4f mu_l %.4f k %.4f dt %.3e z %.2f" % (
			        g, series[-1][1], P, servo_st["p_filtered"], p_target, series[-1][4], series[-1][5], series[-1][6], servo_st["k"], O.dt,
			        2.0 * len([i for i in O.interactions if i.isReal and i.phys.contact]) / args.n))
			sys.stdout.flush()
			next_print += args.print_strain
	w_avg = time.time() - w1
	win = [x for x in series if x[0] > args.transient]

	col = lambda j: [x[j] for x in win]
	out["servo"] = {"p_target": p_target, "gain": args.servo_gain, "integral_gain": args.servo_integral, "filter_strain": args.servo_filter,
	                "every_steps": args.servo_every, "updates": servo_st["updates"], "integral_end": servo_st["integral"],
	                "phi_compressed": phi_now, "shear_before_servo_strain": (servo_t0 - t_shear0) * gd}
	out["average"] = {
	        "transient_strain": args.transient,
	        "averaged_strain": win[-1][0] - win[0][0] + (win[1][0] - win[0][0]),
	        "samples": len(win),
	        "blocks": args.blocks,
	        "wall_s": w_avg,
	        "cpu_s_total": time.process_time(),
	        "phi": est(col(1)),
	        "p_p": est(col(2)),
	        "mu": ratio(col(7), col(2)),
	        "mu_c": ratio(col(8), col(2)),
	        "mu_l": ratio(col(9), col(2)),
	        "iv": ratio([eta * gd] * len(win), col(2)),
	        "eta_r": est(col(7)),
	        "mean_dt": (O.time - t0) / max(1, O.iter - it0),
	        "steps": O.iter - it0,
	}
	out["series_columns"] = ["strain", "phi", "P", "P_filtered", "mu", "mu_c", "mu_l", "tau", "tau_c", "tau_l"]
	out["series"] = series
	nc, sc, nl, sl = stresses()
	g = getStress()
	out["sign_check"] = {"law_total_xy": (nc + sc + nl + sl)[0, 1], "getStress_xy": g[0, 1], "law_total_yy": (nc + sc + nl + sl)[1, 1], "getStress_yy": g[1, 1]}
# --- steady-state averages at imposed volume (optional)
elif args.average > 0:
	every = max(1, int(round(args.sample_strain / (O.dt * gd))))
	run_chunks(int(round(args.transient / (O.dt * gd))), chunk=every)
	n_samples = int(round(args.average / args.sample_strain))
	S = {"tau": [], "p": [], "tau_c": [], "tau_ln": [], "tau_ls": [], "tau_kin": [], "p_c": []}
	w1 = time.time()
	for s in range(n_samples):
		O.run(every, True)
		flip_if_needed()
		nc, sc, nl, sl = stresses()
		tot = nc + sc + nl + sl
		kin = getTotalDynamicStress()
		S["tau"].append(tot[0, 1])
		S["p"].append(-tot[1, 1])
		S["tau_c"].append((nc + sc)[0, 1])
		S["tau_ln"].append(nl[0, 1])
		S["tau_ls"].append(sl[0, 1])
		S["p_c"].append(-(nc + sc)[1, 1])
		S["tau_kin"].append(kin[0, 1])
	w_avg = time.time() - w1

	out["average"] = {
	        "transient_strain": args.transient,
	        "averaged_strain": n_samples * every * O.dt * gd,
	        "samples": n_samples,
	        "blocks": args.blocks,
	        "wall_s": w_avg,
	        "eta_r": est(S["tau"]),  # sigma_xy / (eta gammadot), contact + lubrication
	        "p_p": est(S["p"]),
	        "mu": ratio(S["tau"], S["p"]),
	        "mu_c": ratio(S["tau_c"], S["p"]),
	        "mu_ln": ratio(S["tau_ln"], S["p"]),
	        "mu_ls": ratio(S["tau_ls"], S["p"]),
	        "iv": ratio([gd * eta] * n_samples, S["p"]),
	        "phi": {"mean": phi_now, "sem": 0.0},
	        "tau_kin_over_tau": ratio(S["tau_kin"], S["tau"]),
	}
	nc, sc, nl, sl = stresses()
	g = getStress()
	out["sign_check"] = {"law_total_xy": (nc + sc + nl + sl)[0, 1], "getStress_xy": g[0, 1], "law_total_yy": (nc + sc + nl + sl)[1, 1], "getStress_yy": g[1, 1]}

print("RESULT " + dump())
