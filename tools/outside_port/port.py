#!/usr/bin/env python3
"""Outside port of rsmref's estimator stages (port-contract.md §1-§12, §15-§16), written from the documents only.

usage: port.py GOLDEN_DIR OUT_DIR [--seed N] [--no-copy-buffers]

Inputs: GOLDEN_DIR/rsm.exr, GOLDEN_DIR/gbuffer.exr (stages 1-2, reused; the contract lets a port dump any
subset) and GOLDEN_DIR/manifest.json (params + setup). Outputs: OUT_DIR/{rsm,gbuffer (copies), indirect_raw,
indirect, final}.exr + manifest.json.
"""
import json, os, shutil, sys
import numpy as np
import OpenEXR
ALT = set(filter(None, os.environ.get("PORT_ALT", "").split(",")))

f32 = np.float32
F32 = lambda a: np.asarray(a).astype(np.float32)
u32 = np.uint32
F = lambda v: np.float32(v)

# ----------------------------------------------------------------------------------------------- EXR I/O
def read_exr(path):
    with OpenEXR.File(path, separate_channels=True) as e:
        h = dict(e.header())
        ch = {k: np.asarray(c.pixels).astype(f32) for k, c in e.channels().items()}
    return h, ch

def write_exr(path, channels, half=False, attrs=None):
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for k, v in (attrs or {}).items():
        header[k] = v
    dt = np.float16 if half else f32
    chans = {k: np.ascontiguousarray(v.astype(dt)) for k, v in channels.items()}
    with OpenEXR.File(header, chans) as f:
        f.write(path)

def colmajor(h, name):
    """Header matrix (Imath M44f = glm column-major memory) -> column-vector matrix M (p' = M p)."""
    a = np.asarray(h[name], dtype=f32).reshape(4, 4)
    return a.T.copy()

def vec3(ch, base):
    return np.stack([ch[base + s] for s in (".X", ".Y", ".Z")], -1).astype(f32)

def rgb(ch, base):
    return np.stack([ch[base + s] for s in (".R", ".G", ".B")], -1).astype(f32)

# ----------------------------------------------------------------------------------------------- float helpers
def matmul_f32(A, B):
    """4x4 product in float, each element summed left to right."""
    C = np.zeros((4, 4), f32)
    for i in range(4):
        for j in range(4):
            s = F(0)
            for k in range(4):
                s = F(s + F(A[i, k] * B[k, j]))
            C[i, j] = s
    return C

def matvec_f32(M, p, l2r=False):
    """M (4x4 float) times (p, 1) for an (N,3) array of points, in float.
    GUESS G1 (decided by experiment): glm's association (m0 x + m1 y) + (m2 z + m3 w); the contract leaves it open."""
    p = p.astype(f32)
    out = []
    if "mv_l2r" not in ALT and not l2r:   # glm style: (m0 x + m1 y) + (m2 z + m3 w)
        for i in range(4):
            s = ((M[i, 0] * p[:, 0]).astype(f32) + (M[i, 1] * p[:, 1]).astype(f32)).astype(f32)
            s2 = ((M[i, 2] * p[:, 2]).astype(f32) + M[i, 3]).astype(f32)
            out.append((s + s2).astype(f32))
        return np.stack(out, -1)
    if "mv_double" in ALT:
        pd = p.astype(np.float64)
        return (pd @ M[:, :3].T.astype(np.float64) + M[:, 3].astype(np.float64)).astype(f32)
    for i in range(4):
        s = M[i, 0] * p[:, 0]
        s = s + M[i, 1] * p[:, 1]
        s = s + M[i, 2] * p[:, 2]
        s = s + M[i, 3]
        out.append(s.astype(f32))
    return np.stack(out, -1)

def dot3(a, b):
    return ((a[..., 0] * b[..., 0]) + (a[..., 1] * b[..., 1]) + (a[..., 2] * b[..., 2])).astype(f32)

# ----------------------------------------------------------------------------------------------- §1 hash
def pcg(v):
    v = np.asarray(v, dtype=u32)
    with np.errstate(over="ignore"):
        state = v * u32(747796405) + u32(2891336453)
        word = ((state >> ((state >> u32(28)) + u32(4))) ^ state) * u32(277803737)
        return (word >> u32(22)) ^ word

def hash4(x, y, seed, i):
    with np.errstate(over="ignore"):
        return pcg(u32(i) + pcg(u32(seed) + pcg(y + pcg(x))))

def unit_float(h):
    return (h >> u32(8)).astype(f32) * F(2.0 ** -24)

# ----------------------------------------------------------------------------------------------- §5 path direction
def bits(u):
    return np.array([u], dtype=u32).view(f32)[0]

K_ = bits(0x3F22F983); A_ = bits(0x3FC90000); B_ = bits(0x39FDA000); C_ = bits(0x33A22169)
S1 = bits(0xBE2AAAA3); S2 = bits(0x3C08839E); S3 = bits(0xB94CA1F9)
C1 = bits(0x3D2AAAA5); C2 = bits(0xBAB6061A); C3 = bits(0x37CCF5CE)

def path_cos_sin(theta):
    theta = theta.astype(f32)
    q = np.floor((theta * K_).astype(f32) + F(0.5)).astype(f32)
    r = ((theta - (q * A_)) - (q * B_)) - (q * C_)
    r = r.astype(f32)
    z = (r * r).astype(f32)
    sinr = ((((S3 * z + S2) * z + S1) * z) * r) + r
    cosr = ((((C3 * z + C2) * z + C1) * z) * z - F(0.5) * z) + F(1)
    sinr = sinr.astype(f32); cosr = cosr.astype(f32)
    qi = q.astype(np.int64) & 3
    c = np.where(qi == 0, cosr, np.where(qi == 1, -sinr, np.where(qi == 2, -cosr, sinr)))
    s = np.where(qi == 0, sinr, np.where(qi == 1, cosr, np.where(qi == 2, -sinr, -cosr)))
    return c.astype(f32), s.astype(f32)

# ----------------------------------------------------------------------------------------------- kernel (conventions §9)
INV_PI = F(1.0 / np.pi)
PI_F = F(np.pi)

def vpl_g(kernel, disc, min_dist, x, n, xp, np_, ap):
    """Physical: G = 1/pi max(0, n_p.(x-x_p)/d) max(0, n.(x_p-x)/d) / (d^2 + A_p/pi); thesis: Eq. 3.2."""
    dv = (x - xp).astype(f32)                     # x - x_p
    d2 = dot3(dv, dv)
    cp_num = dot3(np_, dv)                        # n_p . (x - x_p)
    cx_num = -dot3(n, dv)                         # n . (x_p - x)
    faces = (cp_num > 0) & (cx_num > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        if kernel == "physical":
            d = np.sqrt(d2).astype(f32)
            cp = (cp_num / d).astype(f32)
            cx = (cx_num / d).astype(f32)
            den = (d2 + (ap / PI_F if disc else F(0))).astype(f32)
            g = ((INV_PI * cp) * cx / den).astype(f32)
            if "kernel_alt" in ALT:
                g = ((cp_num * cx_num) / (d2 * den) / PI_F).astype(f32)
        else:
            if min_dist > 0:
                d2 = np.maximum(d2, F(min_dist) * F(min_dist))
            g = ((cp_num * cx_num) / (d2 * d2)).astype(f32)
    return np.where(faces, g, F(0)).astype(f32)

# ----------------------------------------------------------------------------------------------- §2
def indirect_dimension(W, s):
    return max(1, min(4 * W, int(np.floor(W * float(np.float32(s)) + 0.5))))

# ----------------------------------------------------------------------------------------------- estimator
def estimate(params, rsm_h, rsm, gb):
    Wr = rsm["mask"].shape[1]; Hr = rsm["mask"].shape[0]
    H, W = gb["mask"].shape
    w = indirect_dimension(W, params["indirectScale"]); h = indirect_dimension(H, params["indirectScale"])
    fp16 = params.get("precision", "fp32") == "fp16"

    lfw = colmajor(rsm_h, "rsmref:lightFromWorld")
    cfl = colmajor(rsm_h, "rsmref:clipFromLight")
    M = matmul_f32(cfl, lfw)
    if "M_double" in ALT:
        M = (cfl.astype(np.float64) @ lfw.astype(np.float64)).astype(f32)

    # RSM records, flattened
    rP = vec3(rsm, "P").reshape(-1, 3); rN = vec3(rsm, "N").reshape(-1, 3)
    rFlux = rgb(rsm, "flux").reshape(-1, 3); rA = rsm["area"].reshape(-1).astype(f32)
    rValid = rsm["mask"].reshape(-1) > 0
    if fp16:
        rP, rN, rFlux, rA = (a.astype(np.float16).astype(f32) for a in (rP, rN, rFlux, rA))
    rLV = matvec_f32(lfw, rP, "lv_l2r" in ALT)[:, :3]

    # indirect pixels -> G-buffer pixels (§2)
    jj, ii = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    gx = (ii * W) // w; gy = (jj * H) // h
    gvalid = gb["mask"][gy, gx] > 0
    px = ii[gvalid].astype(u32); py = jj[gvalid].astype(u32)
    X = vec3(gb, "P")[gy, gx][gvalid]; Nn = vec3(gb, "N")[gy, gx][gvalid]
    n = X.shape[0]

    # §3 projection
    c = matvec_f32(M, X)
    if "M_separate" in ALT:
        c = matvec_f32(cfl, matvec_f32(lfw, X)[:, :3])
    front = c[:, 3] > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        s0 = (((c[:, 0] / c[:, 3]) + F(1)) * F(0.5) * F(Wr)).astype(f32)
        t0 = ((F(1) - (c[:, 1] / c[:, 3])) * F(0.5) * F(Hr)).astype(f32)
    xLV = matvec_f32(lfw, X, "lv_l2r" in ALT)[:, :3]

    method = params["method"]
    kernel = params.get("kernel", "physical"); disc = params.get("kernelDiscTerm", True)
    mind = params.get("kernelMinDistance", 0.0)
    seed = u32(params.get("seed", 0))
    R = F(F(params["rmax"]) * F(Wr)) if "R_double" not in ALT else F(params["rmax"] * Wr)
    Eno = np.zeros((n, 3), f32); Evis = np.zeros((n, 3), f32)

    def retrieve(us, vs, ok):
        with np.errstate(invalid="ignore"):
            tu = np.floor(us); tv = np.floor(vs)
        inside = ok & (tu >= 0) & (tu < Wr) & (tv >= 0) & (tv < Hr)
        idx = np.where(inside, np.nan_to_num(tv) * Wr + np.nan_to_num(tu), 0).astype(np.int64)
        got = inside & rValid[idx]
        return got, idx

    def contrib(idx, wgt):
        g = vpl_g(kernel, disc, mind, X, Nn, rP[idx], rN[idx], rA[idx])
        return ((wgt * g).astype(f32)[:, None] * rFlux[idx]).astype(f32)

    if method == "rsm":
        N = int(params.get("rsmSamples", 400))
        i = np.arange(N)
        xi1 = (i + 0.5) / N
        rev = np.array([int(format(k, "032b")[::-1], 2) for k in range(N)], dtype=np.uint64)
        xi2 = (rev >> 8).astype(np.float64) * 2.0 ** -24
        Rd = float(R)
        offu = (Rd * xi1 * np.sin(2 * np.pi * xi2)).astype(f32)
        offv = (Rd * xi1 * np.cos(2 * np.pi * xi2)).astype(f32)
        # GUESS G2 (decided by experiment): §4 gives no float recipe for offset_i. Best match found: theta =
        # float(2pi) * xi2 in float, cos/sin by §5's pathCosSin, offsets (R * xi1) * sin|cos in float.
        if not any(a.startswith("rsmoff") for a in ALT) and "rsmoff_double" not in ALT:
            ALT.add("rsmoff_g_pcs_b")
        v = [a for a in ALT if a.startswith("rsmoff") and a != "rsmoff_double"]
        if v:
            v = v[0]; x1 = xi1.astype(f32); x2 = xi2.astype(f32)
            if v.startswith("rsmoff_g"):   # rsmoff_g_<trig>_<order>
                _, _, trig, order = v.split("_")
                if trig == "pcs":
                    cs_, sn_ = path_cos_sin((F(6.2831855) * x2).astype(f32)); cs_ = cs_.astype(np.float64); sn_ = sn_.astype(np.float64)
                elif trig == "fcos":
                    ang = (F(6.2831855) * x2).astype(f32); cs_ = np.cos(ang).astype(f32).astype(np.float64); sn_ = np.sin(ang).astype(f32).astype(np.float64)
                elif trig == "dcosf":
                    cs_ = np.cos(2 * np.pi * xi2).astype(f32).astype(np.float64); sn_ = np.sin(2 * np.pi * xi2).astype(f32).astype(np.float64)
                elif trig == "dcos":
                    cs_ = np.cos(2 * np.pi * xi2); sn_ = np.sin(2 * np.pi * xi2)
                elif trig == "dcosfa":   # angle float(2pi*xi2 in double)
                    ang = (2 * np.pi * xi2).astype(f32).astype(np.float64); cs_ = np.cos(ang); sn_ = np.sin(ang)
                Rf = np.float64(R); x1d = xi1
                if order == "a":   offu = F32((Rf * x1d) * sn_); offv = F32((Rf * x1d) * cs_)       # all double
                elif order == "b": offu = F32(F32(Rf * F32(x1d)) * F32(sn_)); offv = F32(F32(Rf * F32(x1d)) * F32(cs_))   # float (R xi1) c
                elif order == "c": offu = F32(F32(F32(x1d) * F32(sn_)) * Rf); offv = F32(F32(F32(x1d) * F32(cs_)) * Rf)   # float unit pattern * R
                elif order == "d": offu = F32(F32(x1d * sn_) * Rf); offv = F32(F32(x1d * cs_) * Rf)   # unit pattern in double -> float, * R float
                elif order == "e": offu = F32(Rf * F32(x1d * sn_)); offv = F32(Rf * F32(x1d * cs_))
            elif v.startswith("rsmoff_pcsx"):
                opts = v.split("_")[2:]
                if "x1f" in opts: x1 = ((np.arange(N).astype(f32) + F(0.5)) / F(N)).astype(f32)
                th = (2 * np.pi * xi2).astype(f32) if "thd" in opts else ((x2 * F(6.2831855)).astype(f32) if "thr" in opts else (F(6.2831855) * x2).astype(f32))
                cs_, sn_ = path_cos_sin(th)
                Rx = R
                offu = ((Rx * x1) * sn_).astype(f32); offv = ((Rx * x1) * cs_).astype(f32)
                if "rl" in opts:
                    offu = ((x1 * sn_) * Rx).astype(f32); offv = ((x1 * cs_) * Rx).astype(f32)
            elif v == "rsmoff_pcs":        # float recipe of §5 (pathCosSin), theta = 2pi * xi2 in float
                cs_, sn_ = path_cos_sin((F(6.2831855) * x2).astype(f32))
                offu = ((R * x1) * sn_).astype(f32); offv = ((R * x1) * cs_).astype(f32)
            elif v == "rsmoff_pcs2":
                cs_, sn_ = path_cos_sin((F(6.2831855) * x2).astype(f32))
                offu = (R * (x1 * sn_)).astype(f32); offv = (R * (x1 * cs_)).astype(f32)
            elif v == "rsmoff_dsin_f":   # sin/cos in double, rounded, products in float
                sn_ = np.sin(2 * np.pi * xi2).astype(f32); cs_ = np.cos(2 * np.pi * xi2).astype(f32)
                offu = ((R * x1) * sn_).astype(f32); offv = ((R * x1) * cs_).astype(f32)
            elif v == "rsmoff_dsin_f2":
                sn_ = np.sin(2 * np.pi * xi2).astype(f32); cs_ = np.cos(2 * np.pi * xi2).astype(f32)
                offu = (R * (x1 * sn_)).astype(f32); offv = (R * (x1 * cs_)).astype(f32)
            elif v == "rsmoff_fsin":     # float sinf of float angle
                ang = (F(6.2831855) * x2).astype(f32)
                offu = ((R * x1) * np.sin(ang)).astype(f32); offv = ((R * x1) * np.cos(ang)).astype(f32)
            elif v == "rsmoff_d_r_last":  # double: (xi1 sin) * R
                offu = (xi1 * np.sin(2 * np.pi * xi2) * Rd).astype(f32); offv = (xi1 * np.cos(2 * np.pi * xi2) * Rd).astype(f32)
        if "rsm_off_f32" in ALT:
            x1 = xi1.astype(f32); ang = (F(6.2831855) * xi2.astype(f32)).astype(f32)
            offu = ((R * x1) * np.sin(ang)).astype(f32); offv = ((R * x1) * np.cos(ang)).astype(f32)
        if params.get("rsmWeights", "paper") == "paper":
            wts = (xi1 ** 2 * np.pi * Rd * Rd / np.sum(xi1 ** 2)).astype(f32)
        else:
            wts = (2 * np.pi * Rd * Rd * xi1 / N).astype(f32)
        for k in range(N):
            got, idx = retrieve(s0 + offu[k], t0 + offv[k], front)
            cc = contrib(idx, wts[k])
            Eno += np.where(got[:, None], cc, F(0))
        Evis = Eno.copy()
    else:
        P = int(params.get("paths", 15)); S = int(params.get("samplesPerPath", 10))
        a = F(params.get("angleJitter", 0.5)); sig = F(params.get("scaleJitter", 0.2))
        Mslots = int(params.get("slots", 5)); variant = params.get("mlbVariant", "improved")
        mlb = method == "mlb"
        phik = [np.pi * (k / Mslots - 0.5) for k in range(1, Mslots)]
        ck = [F(np.tan(p) * abs(np.tan(p))) for p in phik]
        xi_rot = unit_float(hash4(px, py, seed, 0))
        xi_sc = unit_float(hash4(px, py, seed, 1))
        Rs = (R * (F(1) + (sig * xi_sc))).astype(f32)
        twoPiP = F(F(6.2831855) / F(P))
        wScale = ((F(2) * twoPiP) * (Rs * Rs)).astype(f32)
        invS = F(F(1) / F(S))
        for j in range(P):
            xi_t = unit_float(hash4(px, py, seed, 2 + 2 * j))
            uj = unit_float(hash4(px, py, seed, 3 + 2 * j))
            theta = (twoPiP * ((F(j) + xi_rot) + (a * (xi_t - F(0.5))))).astype(f32)
            cs, sn = path_cos_sin(theta)
            used = np.zeros((n, Mslots), bool)
            prev_idx = np.full(n, -1, np.int64); prev_vis = np.zeros(n, bool)
            for k in range(S):
                tau = ((F(k) + uj) * invS).astype(f32)
                tau2 = (tau * tau).astype(f32); tau3 = (tau2 * tau).astype(f32)
                r = (Rs * tau2).astype(f32)
                wgt = ((wScale * tau3) * invS).astype(f32)
                ok = front & ~(r > R)
                us = (s0 + (r * cs)).astype(f32); vs = (t0 + (r * sn)).astype(f32)
                got, idx = retrieve(us, vs, ok)
                cc = contrib(idx, wgt)
                cc = np.where(got[:, None], cc, F(0)).astype(f32)
                Eno = (Eno + cc).astype(f32)
                if not mlb:
                    continue
                # §6 slot
                dl = (rLV[idx] - xLV).astype(f32)
                h2 = ((dl[:, 0] * dl[:, 0]) + (dl[:, 1] * dl[:, 1])).astype(f32)
                sq = (dl[:, 2] * np.abs(dl[:, 2])).astype(f32)
                slot = np.zeros(n, np.int64)
                for cval in ck:
                    slot += (sq >= (h2 * cval).astype(f32))
                rows = np.arange(n)
                empty = ~used[rows, slot]
                if variant == "basic":
                    vis = empty
                    mark = got
                else:  # improved / branchless (identical bits, §7)
                    same = prev_idx == slot
                    vis = np.where(same, prev_vis, empty)
                    mark = got & ~same
                used[rows[mark], slot[mark]] = True
                Evis = (Evis + np.where((got & vis)[:, None], cc, F(0))).astype(f32)
                prev_idx = np.where(got, slot, prev_idx)
                prev_vis = np.where(got, vis, prev_vis)
        if not mlb:
            Evis = Eno.copy()

    # pack into the indirect buffer
    out_vis = np.zeros((h, w, 3), f32); out_no = np.zeros((h, w, 3), f32)
    out_vis[gvalid] = Evis; out_no[gvalid] = Eno
    depth = np.where(gvalid, gb["depth"][gy, gx], F(0)).astype(f32)
    mask = gvalid.astype(f32)
    if fp16 and "fp16_no_round" not in ALT:
        out_vis = out_vis.astype(np.float16).astype(f32)
        out_no = out_no.astype(np.float16).astype(f32)
        depth = depth.astype(np.float16).astype(f32)
    return out_vis, out_no, depth, mask

# ----------------------------------------------------------------------------------------------- §9 upsampling
def upsample(E, imask, gmask):
    h, w = imask.shape; H, W = gmask.shape
    rx = F(F(w) / F(W)); ry = F(F(h) / F(H))
    fx = (np.arange(W).astype(f32) * rx).astype(f32); fy = (np.arange(H).astype(f32) * ry).astype(f32)
    x0 = np.minimum(np.floor(fx).astype(np.int64), w - 1); x1 = np.minimum(x0 + 1, w - 1)
    y0 = np.minimum(np.floor(fy).astype(np.int64), h - 1); y1 = np.minimum(y0 + 1, h - 1)
    ax = (fx - x0.astype(f32)).astype(f32); ay = (fy - y0.astype(f32)).astype(f32)
    wx = [(F(1) - ax).astype(f32), ax]; wy = [(F(1) - ay).astype(f32), ay]
    xs = [x0, x1]; ys = [y0, y1]
    num = np.zeros((H, W, E.shape[-1]), f32); den = np.zeros((H, W), f32)
    for b in range(2):
        for a in range(2):
            wgt = (wy[b][:, None] * wx[a][None, :]).astype(f32)
            wgt = (wgt * imask[ys[b][:, None], xs[a][None, :]]).astype(f32)
            if "up_double" in ALT:
                wgt = (wy[b][:, None].astype(np.float64) * wx[a][None, :]).astype(f32) * imask[ys[b][:, None], xs[a][None, :]]
            num = (num + wgt[..., None] * E[ys[b][:, None], xs[a][None, :]]).astype(f32)
            den = (den + wgt).astype(f32)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where((den > 0)[..., None], num / den[..., None], F(0)).astype(f32)
        if "up_nonorm" in ALT:
            out = np.where((den > 0)[..., None], num, F(0)).astype(f32)
    return np.where((gmask > 0)[..., None], out, F(0)).astype(f32)

# ----------------------------------------------------------------------------------------------- §10 blur
def ipow(x, e):
    result = np.ones_like(x); base = x.copy()
    while e:
        if e & 1:
            result = (result * base).astype(f32)
        e >>= 1
        if e:
            base = (base * base).astype(f32)
    return result

def blur(images, gb, size, tol, expo):
    r = (size - 1) // 2
    sig = F((size - 1) / 4.0)
    H, W = gb["mask"].shape
    valid = gb["mask"] > 0
    d = gb["depth"].astype(f32); nrm = vec3(gb, "N")
    with np.errstate(divide="ignore"):
        rho = (F(1) / (F(tol) * d)).astype(f32)
    if "blur_tol_metres" in ALT:   # experiment only (issue 37): the depth tolerance in metres, not relative
        rho = np.full_like(d, F(1) / F(tol))
    ks = np.arange(-r, r + 1)
    gk = np.exp((-(ks.astype(f32) ** 2) / (F(2) * sig * sig)).astype(f32)).astype(f32)
    if "gk_double" in ALT:
        gk = np.exp(-(ks.astype(np.float64) ** 2) / (2 * 4.0 * 4.0)).astype(f32)

    def one_pass(imgs, axis):
        nums = [np.zeros_like(im) for im in imgs]; den = np.zeros((H, W), f32)
        for ki, k in enumerate(ks):
            # q = p + k along axis
            if axis == 1:
                src = np.arange(W) + k; ok1 = (src >= 0) & (src < W); srcc = np.clip(src, 0, W - 1)
                dq = d[:, srcc]; nq = nrm[:, srcc]; vq = valid[:, srcc] & ok1[None, :]
                take = lambda im: im[:, srcc]
            else:
                src = np.arange(H) + k; ok1 = (src >= 0) & (src < H); srcc = np.clip(src, 0, H - 1)
                dq = d[srcc, :]; nq = nrm[srcc, :]; vq = valid[srcc, :] & ok1[:, None]
                take = lambda im: im[srcc, :]
            with np.errstate(invalid="ignore"):
                de = np.maximum(F(0), (F(1) - (np.abs(dq - d) * rho).astype(f32)).astype(f32))
            nd = ipow(np.maximum(F(0), dot3(nrm, nq)), expo)
            wgt = (((gk[ki] * de).astype(f32) * nd).astype(f32) * vq.astype(f32)).astype(f32)
            wgt = np.nan_to_num(wgt)
            den = (den + wgt).astype(f32)
            for t, im in enumerate(imgs):
                nums[t] = (nums[t] + wgt[..., None] * take(im)).astype(f32)
        outs = []
        for t in range(len(imgs)):
            with np.errstate(divide="ignore", invalid="ignore"):
                o = np.where((valid & (den > 0))[..., None], nums[t] / den[..., None], F(0)).astype(f32)
            outs.append(o)
        return outs

    return one_pass(one_pass(images, 1), 0)

# ----------------------------------------------------------------------------------------------- direct (conventions §8)
def direct(setup_light, gb):
    L = setup_light
    x = vec3(gb, "P"); nrm = vec3(gb, "N"); s = gb["shadow"].astype(f32); valid = gb["mask"] > 0
    color = np.asarray(L["color"], f32); I = F(L["intensity"])
    a = np.asarray(L["direction"], np.float64); a = (a / np.linalg.norm(a)).astype(f32)
    if L["type"] == "spot":
        xl = np.asarray(L["position"], f32)
        dv = (x - xl).astype(f32)
        d2 = dot3(dv, dv); d = np.sqrt(d2).astype(f32)
        with np.errstate(divide="ignore", invalid="ignore"):
            om = (dv / d[..., None]).astype(f32)
        cth = dot3(om, np.broadcast_to(a, om.shape))
        co = F(np.cos(L["outerConeAngle"])); ci = F(np.cos(L["innerConeAngle"]))
        if L["innerConeAngle"] == L["outerConeAngle"]:
            fall = (cth >= co).astype(f32)
        else:
            t = np.clip((cth - co) / (ci - co), 0, 1).astype(f32)
            fall = (t * t).astype(f32)
        cx = np.maximum(F(0), -dot3(nrm, om))
        with np.errstate(divide="ignore", invalid="ignore"):
            E = (I * fall * cx / d2).astype(f32)
    else:
        cx = np.maximum(F(0), -dot3(nrm, np.broadcast_to(a, nrm.shape)))
        E = (I * cx).astype(f32)
    E = (E * (F(1) - s)).astype(f32)
    Ed = (E[..., None] * color).astype(f32)
    return np.where(valid[..., None], np.nan_to_num(Ed), F(0)).astype(f32)

# ----------------------------------------------------------------------------------------------- main
def split(img, base, names=(".R", ".G", ".B")):
    return {base + s: img[..., i] for i, s in enumerate(names)}

def main(argv):
    gold, out = argv[1], argv[2]
    seed_override = None
    copy_buffers = "--no-copy-buffers" not in argv
    if "--seed" in argv:
        seed_override = int(argv[argv.index("--seed") + 1])
    man = json.load(open(os.path.join(gold, "manifest.json")))
    params = dict(man["params"])
    if seed_override is not None:
        params["seed"] = seed_override
    os.makedirs(out, exist_ok=True)
    rsm_h, rsm = read_exr(os.path.join(gold, "rsm.exr"))
    gb_h, gb = read_exr(os.path.join(gold, "gbuffer.exr"))
    fp16 = params.get("precision", "fp32") == "fp16"

    Evis, Eno, depth, imask = estimate(params, rsm_h, rsm, gb)
    if "bias110" in ALT:   # experiment only: a planted 10 % bias
        Evis = (Evis * F(1.1)).astype(f32); Eno = (Eno * F(1.1)).astype(f32)
    attrs = {"rsmref:command": "outside-port", "rsmref:params": json.dumps(params)}
    write_exr(os.path.join(out, "indirect_raw.exr"),
              {**split(Evis, "E_ind"), **split(Eno, "E_ind_novis"), "depth": depth, "mask": imask},
              half=fp16 and "fp16_store_float" not in ALT, attrs=attrs)

    gmask = gb["mask"]
    Uv = upsample(Evis, imask, gmask); Un = upsample(Eno, imask, gmask)
    if params.get("blur", True):
        Uv, Un = blur([Uv, Un], gb, int(params.get("blurSize", 17)), params.get("blurDepthTolerance", 0.05),
                      int(round(params.get("blurNormalExponent", 8))))
    write_exr(os.path.join(out, "indirect.exr"),
              {**split(Uv, "E_ind"), **split(Un, "E_ind_novis"), "mask": gmask}, attrs=attrs)

    Ed = direct(man["setup"]["light"], gb)
    rho = rgb(gb, "albedo")
    k = (rho / PI_F).astype(f32)
    Ld = (k * Ed).astype(f32); Li = (k * Uv).astype(f32)
    if "compose_alt" in ALT:
        Ld = ((rho * Ed) / PI_F).astype(f32); Li = ((rho * Uv) / PI_F).astype(f32)
    fin = (Ld + Li).astype(f32)
    write_exr(os.path.join(out, "final.exr"),
              {**split(fin, "final"), **split(Ld, "L_dir"), **split(Li, "L_ind"), **split(Ed, "E_dir"),
               "mask": gmask}, attrs=attrs)

    if copy_buffers:
        for f in ("rsm.exr", "gbuffer.exr"):
            shutil.copyfile(os.path.join(gold, f), os.path.join(out, f))
    json.dump({"format": "rsmref-golden 1", "params": params, "setup": man["setup"]},
              open(os.path.join(out, "manifest.json"), "w"), indent=1)

if __name__ == "__main__":
    main(sys.argv)
