// The cable's state at a tool pose: θ, the accumulators of Eq. 3, the twist, the balancer's pay-out, and the
// collision model's joint vectors of the tool and its cable.
//
// Part of the compiled kernels: _kernels.cpp includes every part into one translation unit, so the compiler
// sees each hot path whole (no call crosses a file boundary at run time).  Documented in tetherplan/kernels.py.

#pragma once

#include "common.hpp"

namespace {  // internal linkage: the compiler may inline and drop what one translation unit uses

// Python's float modulo: the result takes the divisor's sign.
double wrap_deg(double angle) {
    double m = std::fmod(angle + 180.0, 360.0);
    if (m < 0.0) m += 360.0;
    return m - 180.0;
}

// The cable direction b (tool frame, unit) and the bending θ (deg) at one tool pose.
double cable_one(const double *T, const double *anchor, double *b) {
    const double beta0 = anchor[0] - T[3], beta1 = anchor[1] - T[7], beta2 = anchor[2] - T[11];
    const double norm_beta = std::sqrt(beta0 * beta0 + beta1 * beta1 + beta2 * beta2);
    const double norm_z = std::sqrt(T[2] * T[2] + T[6] * T[6] + T[10] * T[10]);
    const double theta = acos_deg((T[2] * beta0 + T[6] * beta1 + T[10] * beta2) / (norm_z * norm_beta));
    double s = 0.0;
    for (int i = 0; i < 3; ++i) {
        b[i] = T[i] * beta0 + T[4 + i] * beta1 + T[8 + i] * beta2;
        s += b[i] * b[i];
    }
    s = std::sqrt(s);
    for (int i = 0; i < 3; ++i) b[i] /= s;
    return theta;
}

double max_step_deg(const double *b, size_t n) {
    double worst = 0.0;
    for (size_t k = 1; k < n; ++k) {
        const double *x = b + 3 * k, *y = b + 3 * (k - 1);
        const double dot = x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        const double nx = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
        const double ny = std::sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
        const double turn = acos_deg(dot / (nx * ny));
        if (std::isnan(turn)) return turn;  // as np.max
        worst = std::max(worst, turn);
    }
    return worst;
}

// Eq. 3 as docs/method.md reads it: step j counts when b_{j-1} or b_j is inside the region
// (Θ_H, φ_H, w_Θ, w_φ); outside, the accumulators keep their values (the sign memory).
// A cable direction along the tool's axis (its horizontal part at most POLE of its length) has no
// azimuth — atan2 of rounding and IK residuals (~1e-10 of a pose): it is in the region when the region
// reaches the pole, and a step to or from it adds no azimuth change (only the polar one).  1e-6 keeps
// the residuals' azimuth error under the auditor's agreement and costs at most 1e-6 rad of direction.
constexpr double POLE = 1e-6;

void accumulate_into(const double *b, size_t n, const double *region, double start_theta, double start_phi, double *a_theta,
                     double *a_phi) {
    double az_prev = 0.0, polar_prev = 0.0, sum_theta = 0.0, sum_phi = 0.0;
    bool in_prev = false, pole_prev = false;
    for (size_t k = 0; k < n; ++k) {
        const double *x = b + 3 * k;
        const double az = std::atan2(x[1], x[0]) * DEG, polar = acos_deg(x[2]);
        const bool pole = std::hypot(x[0], x[1]) <= POLE * std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
        const bool inside = (pole || std::fabs(wrap_deg(az - region[0])) <= region[2]) && polar >= region[1] - region[3];
        if (k > 0 && (inside || in_prev)) {
            if (!pole && !pole_prev) sum_theta += wrap_deg(az - az_prev);
            sum_phi += polar - polar_prev;
        }
        a_theta[k] = start_theta + sum_theta;
        a_phi[k] = start_phi + sum_phi;
        az_prev = az, polar_prev = polar, in_prev = inside, pole_prev = pole;
    }
}

// The tool's net turn about its own axis z_t (deg) after each pose of a sequence, from ``start``: per step the
// z component of the rotation vector of R_prevᵀ·R_now (the turn in the moving frame), exact for any step under
// half a turn.  This is the twist the tool puts into its cable, whose far end the drum holds (docs/method.md).
void spin_into(const double *poses, size_t n, double start, double *out) {
    double sum = 0.0;
    for (size_t k = 0; k < n; ++k) {
        if (k > 0) {
            const double *A = poses + 16 * (k - 1), *B = poses + 16 * k;
            double D[3][3];
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) D[i][j] = A[i] * B[j] + A[4 + i] * B[4 + j] + A[8 + i] * B[8 + j];
            // |axis| = 2 sin(angle): atan2 keeps small steps exact, where acos of the trace loses half the digits.
            const double x = D[2][1] - D[1][2], y = D[0][2] - D[2][0], z = D[1][0] - D[0][1];
            const double s = std::sqrt(x * x + y * y + z * z);
            const double angle = std::atan2(0.5 * s, 0.5 * (D[0][0] + D[1][1] + D[2][2] - 1.0));
            sum += (s > 1e-300 ? angle / s : 0.5) * z * DEG;
        }
        out[k] = start + sum;
    }
}

// (x, y, z, w) of a rotation matrix (row-major, stride ``ld``), by the formula dividing by its largest component.
void quat_one(const double *R, size_t ld, double *out) {
    auto r = [&](int i, int j) { return R[i * ld + j]; };
    const double m00 = r(0, 0), m11 = r(1, 1), m22 = r(2, 2);
    const double t0 = 1 + m00 + m11 + m22, t1 = 1 + m00 - m11 - m22, t2 = 1 - m00 + m11 - m22, t3 = 1 - m00 - m11 + m22;
    const double best = std::max(std::max(t0, t1), std::max(t2, t3));
    double t;
    if (t0 == best) {
        out[0] = r(2, 1) - r(1, 2), out[1] = r(0, 2) - r(2, 0), out[2] = r(1, 0) - r(0, 1), out[3] = t0, t = t0;
    } else if (t1 == best) {
        out[0] = t1, out[1] = r(0, 1) + r(1, 0), out[2] = r(0, 2) + r(2, 0), out[3] = r(2, 1) - r(1, 2), t = t1;
    } else if (t2 == best) {
        out[0] = r(0, 1) + r(1, 0), out[1] = t2, out[2] = r(1, 2) + r(2, 1), out[3] = r(0, 2) - r(2, 0), t = t2;
    } else {
        out[0] = r(0, 2) + r(2, 0), out[1] = r(1, 2) + r(2, 1), out[2] = t3, out[3] = r(1, 0) - r(0, 1), t = t3;
    }
    const double scale = 0.5 / std::sqrt(t);
    for (int i = 0; i < 4; ++i) out[i] *= scale;
}

std::vector<int64_t> bisection(size_t n) {
    std::vector<int64_t> order;
    order.reserve(n);
    if (n == 0) return order;
    std::vector<bool> seen(n, false);
    order.push_back(static_cast<int64_t>(n - 1));
    seen[n - 1] = true;
    size_t width = n;
    while (order.size() < n) {
        width = (width + 1) / 2;
        for (size_t k = width - 1; k < n; k += width)
            if (!seen[k]) seen[k] = true, order.push_back(static_cast<int64_t>(k));
    }
    return order;
}

constexpr size_t MAX_Q = 64;  // joints of a collision model's configuration (both arms, fingers): a stack buffer's size

// The cable as the packed states lay it out, and the balancer's limits on it (Python: ``kernels.CableLayout``).
struct CableLayout {
    double exempt, piece;      // the strain relief's straight length [m]; the collision pieces' length [m]
    size_t pieces;             // how many collision pieces
    double min_len, max_len;   // the pay-out's range [m]
    double sag, stiff;         // sag: w / 2F [1/m], the cable's weight over twice its tension; stiff: sqrt(EI / F) [m]
    double cos_exit;           // cos of the eyelet's widest exit angle
    size_t nq = 0;             // the robot's configuration entries, ahead of the tool's (set by the kernel that packs)
    size_t rows() const { return nq + 7 + 7 * pieces; }
    // This layout for a robot of ``n`` configuration entries.
    CableLayout for_robot(size_t n) const {
        if (n > MAX_Q) throw nb::value_error("the robot has more joints than the kernels' buffers hold (64)");
        if (pieces < 1) throw nb::value_error("a cable layout has one piece at least (the knee)");
        CableLayout out = *this;
        out.nq = n;
        return out;
    }
};

// The cable paid out, connection point to eyelet, as it hangs (docs/method.md, "The balancer"): the
// strain relief (``exempt``, straight), the chord from its end to the eyelet, what the stiff cable's two
// bends add to it (2·stiff·(1 − cos(angle/2)) each, an elastica under tension: at the strain relief,
// turning by ψ from z_t onto the chord, and at the eyelet, by the exit angle χ from straight down), and
// the sag's (sag·cosα)²·span³/6.  ``cos_psi``: z_t · chord; ``cos_chi``: the chord's vertical share.
double payout(double exempt, double span, double cos_psi, double cos_chi, double cos_a, double sag, double stiff) {
    auto cos_half = [](double c) { return std::sqrt(std::max(0.0, (1.0 + c) / 2.0)); };
    const double k = sag * cos_a;
    return exempt + span + 2.0 * stiff * (2.0 - cos_half(cos_psi) - cos_half(cos_chi)) + k * k * span * span * span / 6.0;
}

// One pose's hanging cable: its pay-out and its exit angle from straight down at the eyelet (deg).
void hang_one(const double *T, const double *anchor, double exempt, double sag, double stiff, double *paid, double *exit_deg) {
    const double e0 = T[3] + exempt * T[2], e1 = T[7] + exempt * T[6], e2 = T[11] + exempt * T[10];
    const double b0 = anchor[0] - e0, b1 = anchor[1] - e1, b2 = anchor[2] - e2;
    const double span = std::sqrt(b0 * b0 + b1 * b1 + b2 * b2), norm = std::max(span, 1e-12);
    const double cos_chi = b2 / norm, cos_a = std::sqrt(std::max(0.0, 1.0 - cos_chi * cos_chi));
    const double cos_psi = (T[2] * b0 + T[6] * b1 + T[10] * b2) / norm;
    *paid = payout(exempt, span, cos_psi, cos_chi, cos_a, sag, stiff);
    *exit_deg = acos_deg(cos_chi);
}

// Column ``c`` (of ``n``) of the collision model's joint vectors: the robot's nq joints, the tool's free
// flyer, and the cable pieces spread evenly over the cable's line to the anchor.  The stiff cable leaves
// the strain relief's end (``exempt`` along z_t from the connection point) along z_t and turns onto a line
// to the anchor offset from that end by 2·stiff·sin(ψ/2) (ψ: z_t to the chord; an elastica under tension,
// docs/method.md), across the chord towards z_t: the pieces start there.  The cable sags below that line,
// as a taut string of weight w per metre under tension F does: by sag·cosα·s·(span − s) at s along it, in
// the vertical plane through it (cosα its horizontal share); each piece runs between its ends on that
// curve; piece 0 (the knee) covers the turn from the strain relief's end onto that line.  Returns whether
// the balancer allows the pose: the hanging pay-out within [min_len, max_len]
// (the stops less their margin), the chord within the exit cone (cos χ >= cos_exit) and the connection
// point below the eyelet.
bool pack_column(double *out, size_t n, size_t c, const double *q, const double *T, const double *anchor, const CableLayout &cl) {
    auto at = [&](size_t row) -> double & { return out[row * n + c]; };
    const size_t nq = cl.nq;
    for (size_t i = 0; i < nq; ++i) at(i) = q[i];
    for (size_t i = 0; i < 3; ++i) at(nq + i) = T[4 * i + 3];
    double quat[4];
    quat_one(T, 4, quat);
    for (size_t i = 0; i < 4; ++i) at(nq + 3 + i) = quat[i];
    const double r0 = T[3] + cl.exempt * T[2], r1 = T[7] + cl.exempt * T[6], r2 = T[11] + cl.exempt * T[10];
    double c0 = anchor[0] - r0, c1 = anchor[1] - r1, c2 = anchor[2] - r2;  // the chord, from the strain relief's end
    const double chord = std::max(std::sqrt(c0 * c0 + c1 * c1 + c2 * c2), 1e-12);
    c0 /= chord, c1 /= chord, c2 /= chord;
    const double cos_psi = T[2] * c0 + T[6] * c1 + T[10] * c2;
    double n0 = T[2] - cos_psi * c0, n1 = T[6] - cos_psi * c1, n2 = T[10] - cos_psi * c2;  // z_t across the chord
    const double nn = std::sqrt(n0 * n0 + n1 * n1 + n2 * n2);  // sin ψ
    const double offset = nn > 1e-12 ? 2.0 * cl.stiff * std::sqrt(std::max(0.0, (1.0 - cos_psi) / 2.0)) / nn : 0.0;
    const double e0 = r0 + offset * n0, e1 = r1 + offset * n1, e2 = r2 + offset * n2;  // where the stiff cable's line starts
    double b0 = anchor[0] - e0, b1 = anchor[1] - e1, b2 = anchor[2] - e2;
    const double span = std::sqrt(b0 * b0 + b1 * b1 + b2 * b2);
    const double norm = std::max(span, 1e-12);
    b0 /= norm, b1 /= norm, b2 /= norm;
    // Quaternion turning z onto b; a cable hanging straight down is turned about x.
    double x = -b1, y = b0, z = 0.0, w = 1.0 + b2;
    if (w < 1e-9) x = 1.0, y = 0.0, z = 0.0, w = 0.0;
    const double qn = std::sqrt(x * x + y * y + z * z + w * w);
    double d0 = b2 * b0, d1 = b2 * b1, d2 = b2 * b2 - 1.0;  // down across the chord: -z + (z.b) b
    const double cos_a = std::sqrt(d0 * d0 + d1 * d1 + d2 * d2);
    if (cos_a > 1e-12) d0 /= cos_a, d1 /= cos_a, d2 /= cos_a;
    auto sag = [&](double s) { return std::max(0.0, cl.sag * cos_a * s * (span - s)); };
    const double usable = std::max(span, cl.piece);
    // Piece 0, the knee: from the strain relief's end towards the line's point a piece further on (sag included),
    // over the stiff cable's turn onto its line, which the line's pieces pass 2·stiff·sin(ψ/2) away.
    {
        const double g = sag(cl.piece);
        double u0 = e0 + b0 * cl.piece + d0 * g - r0, u1 = e1 + b1 * cl.piece + d1 * g - r1, u2 = e2 + b2 * cl.piece + d2 * g - r2;
        const double un = std::sqrt(u0 * u0 + u1 * u1 + u2 * u2);
        u0 /= un, u1 /= un, u2 /= un;
        const size_t r = nq + 7;
        at(r) = r0 + u0 * cl.piece / 2, at(r + 1) = r1 + u1 * cl.piece / 2, at(r + 2) = r2 + u2 * cl.piece / 2;
        double kx = -u1, ky = u0, kz = 0.0, kw = 1.0 + u2;
        if (kw < 1e-9) kx = 1.0, ky = 0.0, kz = 0.0, kw = 0.0;
        const double kn = std::sqrt(kx * kx + ky * ky + kz * kz + kw * kw);
        at(r + 3) = kx / kn, at(r + 4) = ky / kn, at(r + 5) = kz / kn, at(r + 6) = kw / kn;
    }
    const size_t line = cl.pieces - 1;  // the line's pieces, 1..pieces-1, spread evenly along it
    const double denom = static_cast<double>(std::max<size_t>(line - 1, 1));
    for (size_t p = 1; p < cl.pieces; ++p) {
        const double along = (usable - cl.piece) * (static_cast<double>(p - 1) / denom) + cl.piece / 2;
        const double g0 = sag(along - cl.piece / 2), g1 = sag(along + cl.piece / 2), g = (g0 + g1) / 2;
        const size_t r = nq + 7 + 7 * p;
        at(r) = e0 + b0 * along + d0 * g, at(r + 1) = e1 + b1 * along + d1 * g, at(r + 2) = e2 + b2 * along + d2 * g;
        if (g1 == g0) {  // along the chord (no sag, or a piece centred on the span)
            at(r + 3) = x / qn, at(r + 4) = y / qn, at(r + 5) = z / qn, at(r + 6) = w / qn;
            continue;
        }
        double t0 = b0 * cl.piece + d0 * (g1 - g0), t1 = b1 * cl.piece + d1 * (g1 - g0), t2 = b2 * cl.piece + d2 * (g1 - g0);
        const double tn = std::sqrt(t0 * t0 + t1 * t1 + t2 * t2);
        t0 /= tn, t1 /= tn, t2 /= tn;
        double px = -t1, py = t0, pz = 0.0, pw = 1.0 + t2;
        if (pw < 1e-9) px = 1.0, py = 0.0, pz = 0.0, pw = 0.0;
        const double pn = std::sqrt(px * px + py * py + pz * pz + pw * pw);
        at(r + 3) = px / pn, at(r + 4) = py / pn, at(r + 5) = pz / pn, at(r + 6) = pw / pn;
    }
    const double ca = std::sqrt(std::max(0.0, 1.0 - c2 * c2));  // the chord's horizontal share, for the pay-out (hang_one's reading)
    const double paid = payout(cl.exempt, chord, cos_psi, c2, ca, cl.sag, cl.stiff);
    return cl.min_len <= paid && paid <= cl.max_len && c2 >= cl.cos_exit && T[11] < anchor[2];
}



nb::tuple hang(Poses world_T_tool, Fixed<3> anchor, double exempt, double sag, double stiff) {
    const size_t n = world_T_tool.shape(0);
    auto paid = make<double>({n});
    auto exit_deg = make<double>({n});
    for (size_t k = 0; k < n; ++k) hang_one(world_T_tool.data() + 16 * k, anchor.data(), exempt, sag, stiff, paid.data() + k, exit_deg.data() + k);
    return nb::make_tuple(paid, exit_deg);
}

nb::tuple cable(Poses world_T_tool, Fixed<3> anchor) {
    const size_t n = world_T_tool.shape(0);
    auto b = make<double>({n, 3});
    auto theta = make<double>({n});
    for (size_t k = 0; k < n; ++k) theta.data()[k] = cable_one(world_T_tool.data() + 16 * k, anchor.data(), b.data() + 3 * k);
    return nb::make_tuple(b, theta);
}

double max_step(Dirs b) { return max_step_deg(b.data(), b.shape(0)); }

nb::tuple accumulate(Dirs b, Fixed<4> region, double start_theta, double start_phi) {
    const size_t n = b.shape(0);
    auto a_theta = make<double>({n});
    auto a_phi = make<double>({n});
    accumulate_into(b.data(), n, region.data(), start_theta, start_phi, a_theta.data(), a_phi.data());
    return nb::make_tuple(a_theta, a_phi);
}

Out<double> spin(Poses world_T_tool, double start) {
    const size_t n = world_T_tool.shape(0);
    auto out = make<double>({n});
    spin_into(world_T_tool.data(), n, start, out.data());
    return out;
}

Out<double> quat_xyzw(Rotations R) {
    const size_t n = R.shape(0);
    auto out = make<double>({n, 4});
    for (size_t k = 0; k < n; ++k) quat_one(R.data() + 9 * k, 3, out.data() + 4 * k);
    return out;
}

}  // namespace
