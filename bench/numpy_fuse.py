#!/usr/bin/env python3
"""A plain numpy implementation of scfuse's `self-corrective` pipeline, for the side-by-side
benchmark of issue 6 (`cargo bench --bench versus_numpy`).

It follows ../shared/SPEC.md with scfuse's defaults, for world-frame VO logs (no `reset`
column): the CTRA EKF of SPEC §4 on 6x6 numpy arrays (closed-form turn integrals, the series
for |wT| <= 1e-3, masked update with a Cholesky-based solve, Joseph form), the measurement
deriver of §5 (windowed least squares, static test), Algorithm 1 of §6 (grid of side alpha,
K1/K2, every termination rule, the skip rule) and component C of §7 (mutual error, output
selection at beta, divergence, correction vectors, restart of the UWB filter at a stop).

It is written the way a researcher would write it: one Python loop over the merged samples,
numpy for the matrix algebra, the standard csv-free numpy readers and writers. It is an
independent re-implementation, not a binding: the benchmark checks that its output matches
scfuse's row for row.

    python3 bench/numpy_fuse.py PLAN.csv UWB.csv VO.csv OUT.csv
"""

import math
import sys
import time
from collections import deque

import numpy as np

# SPEC §4 defaults (the paper's Q, R, P0 as printed, state order x y v psi omega a).
Q = np.array([0.0625, 0.0625, 1.44e-4, 9e-6, 9e-4, 0.25])
R = np.array([25.0, 25.0, 0.01, 0.01, 0.01, 0.09])
P0 = 1000.0
T0 = 1.0 / 27.0
GAP_S = 1.0
SERIES_LIMIT = 1e-3
# §5
WINDOW_S, V_MIN, K_SIG, A_CLIP = 0.5, 30.0, 3.0, 2000.0
MAX_WINDOW = 4096
# §6
GAMMA, ALPHA, K1, K2, MAX_POINTS = 100.0, 10.0, 100, 500, 20000
HOVER_V, DEPART_V, VS_WINDOW, VS_MIN_SPAN, ABSENT_S = 30.0, 80.0, 0.2, 0.15, 0.3
# §7
BETA, VO_STALE, UWB_STALE = 30.0, 0.1, 0.2


def wrap(a):
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    return w - 2.0 * math.pi if w >= math.pi else w


def integrals(psi, om, t):
    if abs(om * t) > SERIES_LIMIT:
        s0p, c0p = math.sin(psi), math.cos(psi)
        s1p, c1p = math.sin(psi + om * t), math.cos(psi + om * t)
        c0 = (s1p - s0p) / om
        s0 = (c0p - c1p) / om
        c1 = (t * s1p - s0) / om
        s1 = (c0 - t * c1p) / om
        c2 = (t * t * s1p - 2.0 * s1) / om
        s2 = (2.0 * c1 - t * t * c1p) / om
        return (c0, c1, c2), (s0, s1, s2)
    sp, cp = math.sin(psi), math.cos(psi)
    c, s = [0.0] * 3, [0.0] * 3
    for n in range(3):
        e = t ** (n + 1) / (n + 1) - om * om * t ** (n + 3) / (2.0 * (n + 3))
        o = om * t ** (n + 2) / (n + 2) - om ** 3 * t ** (n + 4) / (6.0 * (n + 4))
        c[n] = cp * e - sp * o
        s[n] = sp * e + cp * o
    return c, s


class Ekf:
    def __init__(self, s, t):
        self.s = np.array(s, dtype=float)
        self.P = np.diag(np.full(6, P0))
        self.t = t

    def predict(self, t):
        dt = t - self.t
        if dt <= 0.0:
            return
        x, y, v, psi, om, a = self.s
        c, sn = integrals(psi, om, dt)
        dx, dy = v * c[0] + a * c[1], v * sn[0] + a * sn[1]
        F = np.eye(6)
        F[0, 2], F[0, 3], F[1, 2], F[1, 3] = c[0], -dy, sn[0], dx
        F[0, 4], F[0, 5] = -(v * sn[1] + a * sn[2]), c[1]
        F[1, 4], F[1, 5] = v * c[1] + a * c[2], sn[1]
        F[2, 5], F[3, 4] = dt, dt
        self.s = np.array([x + dx, y + dy, v + a * dt, wrap(psi + om * dt), om, a])
        self.P = F @ self.P @ F.T + np.diag(Q * (dt / T0))
        self.t = t

    def update(self, u, mask):
        idx = np.flatnonzero(mask)
        H = np.eye(6)[idx]
        r = u[idx] - self.s[idx]
        if mask[3]:
            k = int(np.searchsorted(idx, 3))
            r[k] = wrap(r[k])
        Rm = np.diag(R[idx])
        S = H @ self.P @ H.T + Rm
        try:
            L = np.linalg.cholesky(S)
        except np.linalg.LinAlgError:
            return False
        K = np.linalg.solve(L.T, np.linalg.solve(L, H @ self.P)).T
        s_new = self.s + K @ r
        IKH = np.eye(6) - K @ H
        P_new = IKH @ self.P @ IKH.T + K @ Rm @ K.T
        P_new = 0.5 * (P_new + P_new.T)
        if not (np.all(np.isfinite(s_new)) and np.all(np.isfinite(P_new))):
            return False
        s_new[3] = wrap(s_new[3])
        self.s, self.P = s_new, P_new
        return True

    def position_at(self, t):
        dt = min(max(t - self.t, 0.0), 0.2)
        if dt == 0.0:
            return self.s[0], self.s[1]
        x, y, v, psi, om, a = self.s
        c, sn = integrals(psi, om, dt)
        return x + v * c[0] + a * c[1], y + v * sn[0] + a * sn[1]


def slope(h):
    n = len(h)
    if n < 3:
        return 0.0
    a = np.array(h)
    tau = a[:, 0] - a[-1, 0]
    tau -= tau.mean()
    stt = float(tau @ tau)
    return 0.0 if stt <= 1e-12 else float(tau @ (a[:, 1] - a[:, 1].mean())) / stt


class Deriver:
    def __init__(self):
        self.win, self.vh, self.ph = deque(), deque(), deque()

    def clear(self):
        self.win.clear(), self.vh.clear(), self.ph.clear()

    def push(self, t, x, y):
        hz = t - WINDOW_S - 1e-9
        for q in (self.win, self.vh, self.ph):
            while q and q[0][0] < hz:
                q.popleft()
        if len(self.win) == MAX_WINDOW:
            self.win.popleft()
        self.win.append((t, x, y))
        u = np.zeros(6)
        u[0], u[1] = x, y
        xy = np.array([True, True, False, False, False, False])
        n = len(self.win)
        if n < 4:
            return u, xy, None
        w = np.array(self.win)
        tau, dx, dy = w[:, 0] - t, w[:, 1] - x, w[:, 2] - y
        tau, dx, dy = tau - tau.mean(), dx - dx.mean(), dy - dy.mean()
        stt = float(tau @ tau)
        if stt <= 1e-12:
            return u, xy, None
        vx, vy = float(tau @ dx) / stt, float(tau @ dy) / stt
        rss = float(((dx - vx * tau) ** 2 + (dy - vy * tau) ** 2).sum())
        sig_v = math.sqrt(rss / (2.0 * (n - 2.0)) / stt)
        speed = math.hypot(vx, vy)
        mask = np.ones(6, dtype=bool)
        if speed <= max(V_MIN, K_SIG * sig_v):
            self.vh.append((t, 0.0))
            self.ph.clear()
            mask[3] = False
            return u, mask, None
        psi = math.atan2(vy, vx)
        unwrapped = self.ph[-1][1] + wrap(psi - self.ph[-1][1]) if self.ph else psi
        self.vh.append((t, speed))
        self.ph.append((t, unwrapped))
        u[2], u[3], u[4] = speed, psi, 0.0
        u[5] = min(max(slope(self.vh), -A_CLIP), A_CLIP)
        return u, mask, psi


class Tracker:
    def __init__(self):
        self.ekf, self.der = None, Deriver()

    def push(self, t, x, y):
        init = self.ekf is None or t - self.ekf.t > GAP_S
        if init:
            self.der.clear()
        u, mask, psi = self.der.push(t, x, y)
        if not init:
            self.ekf.predict(t)
            init = not self.ekf.update(u, mask)
        if init:
            self.ekf = Ekf([x, y, 0.0, psi if psi is not None else 0.0, 0.0, 0.0], t)
            self.ekf.update(u, mask)

    def restart(self, p):
        if self.ekf is not None:
            psi = self.ekf.s[3]
            self.ekf.s = np.array([p[0], p[1], 0.0, psi, 0.0, 0.0])
            self.ekf.P = np.diag(np.full(6, P0))


def near(p, s):
    return p is not None and math.hypot(p[0] - s[0], p[1] - s[1]) <= GAMMA


class Detector:
    """Algorithm 1 over the plan (SPEC §6)."""

    def __init__(self, plan):
        self.plan, self.next, self.last_ended, self.act = plan, 0, None, None
        self.pts, self.cnt, self.grid = [], [], {}

    def _within(self, s, y_u, y_o):
        return near(y_u, s) or near(y_o, s)

    def _start(self, k, t):
        self.pts, self.cnt, self.grid, self.next = [], [], {}, k
        self.act = dict(stop=k, t0=t, last=t, hov=False, best=None)

    def _end(self, t, reason):
        a, self.act = self.act, None
        self.last_ended, self.next = a["stop"], a["stop"] + 1
        est = self.pts[a["best"]] if a["best"] is not None else None
        return dict(stop=a["stop"], t_end=t, est=est, reason=reason)

    def _insert(self, z):
        a = self.act
        cx, cy = math.floor(z[0] / ALPHA), math.floor(z[1] / ALPHA)
        idx, count = len(self.pts), 0
        for gx in (cx - 1, cx, cx + 1):
            for gy in (cy - 1, cy, cy + 1):
                for j in self.grid.get((gx, gy), ()):
                    q = self.pts[j]
                    if math.hypot(q[0] - z[0], q[1] - z[1]) <= ALPHA:
                        count += 1
                        self.cnt[j] += 1
                        self._consider(j)
        self.pts.append(z)
        self.cnt.append(count)
        self._consider(idx)
        self.grid.setdefault((cx, cy), []).append(idx)
        if self.cnt[a["best"]] >= K2:
            return "k2"
        return "cap" if len(self.pts) >= MAX_POINTS else None

    def _consider(self, j):
        b = self.act["best"]
        if b is None or self.cnt[j] > self.cnt[b] or (self.cnt[j] == self.cnt[b] and j < b):
            self.act["best"] = j

    def step(self, t, y_u, y_o=None, speed=None, is_uwb=False):
        ended, skipped, started = None, [], None
        a = self.act
        if a is not None:
            s = self.plan[a["stop"]]
            reason = None
            if self._within(s, y_u, y_o):
                a["last"] = t
            elif t - a["last"] >= ABSENT_S:
                reason = "absent"
            if reason is None and speed is not None:
                if speed < HOVER_V:
                    a["hov"] = True
                elif a["hov"] and speed > DEPART_V:
                    reason = "departure"
            if reason is None and a["stop"] + 1 < len(self.plan) and near(y_u, self.plan[a["stop"] + 1]):
                reason = "next"
            if reason is not None:
                ended = self._end(t, reason)
        if self.act is None and ended is None and self.next < len(self.plan):
            if self._within(self.plan[self.next], y_u, y_o):
                self._start(self.next, t)
                started = self.next
            elif speed is not None and speed < HOVER_V:
                ign = self.plan[self.last_ended] if self.last_ended is not None else None
                for j in range(self.next + 1, len(self.plan)):
                    sj = self.plan[j]
                    if not (ign is not None and near(ign, sj)) and self._within(sj, y_u, y_o):
                        skipped = list(range(self.next, j))
                        self._start(j, t)
                        started = j
                        break
        if self.act is not None and is_uwb and near(y_u, self.plan[self.act["stop"]]):
            r = self._insert(y_u)
            if r is not None:
                ended = self._end(t, r)
        return ended, skipped, started


class SelfCorrective:
    def __init__(self, plan):
        self.uwb, self.det = Tracker(), Detector(plan)
        self.plan = plan
        self.vs = deque()
        self.w = np.zeros(2)
        self.last_uwb_t = self.last_vo_t = None
        self.last_ok, self.diverged = True, False
        self.inst_vo = []
        self.out = []  # (t, x, y, source, mutual)

    def _handle(self, step):
        ended, skipped, started = step
        if ended is not None:
            self._end_instance(ended)
        if started is not None:
            self.inst_vo = []

    def _end_instance(self, e):
        s_i = self.plan[e["stop"]]

        def closest(target, hover_only):
            c = [p for p, h in self.inst_vo if h or not hover_only]
            if not c:
                return None
            a = np.array(c)
            return a[int(np.argmin(np.hypot(a[:, 0] - target[0], a[:, 1] - target[1])))]

        est = None
        if not self.diverged:
            est = closest(s_i, True)
            if est is None:
                est = e["est"]
        elif e["est"] is not None:
            est = np.array(e["est"])
            y_oi = closest(est, True)
            if y_oi is None:
                y_oi = closest(est, False)
            if y_oi is not None:
                d = est - y_oi
                if math.hypot(d[0], d[1]) >= BETA:
                    self.w = self.w + d
        else:
            est = closest(s_i, True)
        if est is not None:
            self.uwb.restart(est)
        elif self.uwb.ekf is not None:
            self.uwb.restart(self.uwb.ekf.s[:2].copy())
        self.diverged = False
        self.inst_vo = []

    def push_uwb(self, t, x, y):
        self.uwb.push(t, x, y)
        self.last_uwb_t = t
        y_u = (self.uwb.ekf.s[0], self.uwb.ekf.s[1])
        self._handle(self.det.step(t, y_u, is_uwb=True))
        if self.last_vo_t is None or t - self.last_vo_t > VO_STALE:
            self.out.append((t, self.uwb.ekf.s[0], self.uwb.ekf.s[1], "uwb", None))

    def push_vo(self, t, x, y):
        vs = self.vs
        while vs and vs[0][0] < t - VS_WINDOW - 1e-9:
            vs.popleft()
        if len(vs) >= MAX_WINDOW:
            vs.popleft()
        vs.append((t, x, y))
        span = vs[-1][0] - vs[0][0]
        speed = None
        if span >= VS_MIN_SPAN:
            speed = math.hypot(vs[-1][1] - vs[0][1], vs[-1][2] - vs[0][2]) / span
        hovering = speed is not None and speed < HOVER_V
        y_u = self.uwb.ekf.position_at(t) if self.uwb.ekf is not None else None
        y_o = (x + self.w[0], y + self.w[1])
        step = self.det.step(t, y_u, y_o, speed)
        self._handle(step)
        y_o = (x + self.w[0], y + self.w[1])
        if self.det.act is not None:
            self.inst_vo.append((y_o, hovering))
        self.last_vo_t = t
        if step[0] is not None and self.uwb.ekf is not None:
            y_u = self.uwb.ekf.position_at(t)
        fresh = self.last_uwb_t is not None and t - self.last_uwb_t <= UWB_STALE
        if y_u is None:
            self.out.append((t, y_o[0], y_o[1], "vo", None))
        elif not fresh:
            p, src = (y_o, "vo") if self.last_ok else (y_u, "uwb")
            self.out.append((t, p[0], p[1], src, None))
        else:
            e = math.hypot(y_o[0] - y_u[0], y_o[1] - y_u[1])
            ok = e < BETA
            self.last_ok = ok
            if not ok:
                self.diverged = True
            p, src = (y_o, "vo") if ok else (y_u, "uwb")
            self.out.append((t, p[0], p[1], src, e))

    def finish(self, t):
        if self.det.act is not None:
            self._end_instance(self.det._end(t, "end"))


def read(path, cols):
    with open(path) as f:
        header = f.readline().strip().split(",")
    a = np.loadtxt(path, delimiter=",", skiprows=1, usecols=[header.index(c) for c in cols], ndmin=2)
    return a


def main():
    plan_p, uwb_p, vo_p, out_p = sys.argv[1:5]
    t0 = time.perf_counter()
    plan = [tuple(r) for r in read(plan_p, ["x_mm", "y_mm"])]
    uwb = read(uwb_p, ["t_s", "x_mm", "y_mm"])
    vo = read(vo_p, ["t_s", "x_mm", "y_mm"])
    # Merge in timestamp order, UWB first on equal times (SPEC §2).
    t_all = np.concatenate([uwb[:, 0], vo[:, 0]])
    kind = np.concatenate([np.zeros(len(uwb)), np.ones(len(vo))])
    order = np.lexsort((kind, t_all))
    xy = np.concatenate([uwb[:, 1:3], vo[:, 1:3]])
    sc = SelfCorrective(plan)
    t_last = 0.0
    for i in order:
        t, (x, y) = float(t_all[i]), xy[i]
        if kind[i] == 0:
            sc.push_uwb(t, float(x), float(y))
        else:
            sc.push_vo(t, float(x), float(y))
        t_last = t
    sc.finish(t_last)
    with open(out_p, "w") as f:
        f.write("t_s,x_mm,y_mm,source,mutual_err_mm\n")
        for t, x, y, src, e in sc.out:
            f.write(f"{t:.6f},{x:.3f},{y:.3f},{src},{'' if e is None else f'{e:.3f}'}\n")
    print(f"numpy: {len(order)} samples, {len(sc.out)} rows in {time.perf_counter() - t0:.2f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
