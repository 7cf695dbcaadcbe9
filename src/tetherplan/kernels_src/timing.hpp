// Time parameterization: TOPP-RA and the blended paths of a trajectory's pieces.
//
// Part of the compiled kernels: _kernels.cpp includes every part into one translation unit, so the compiler
// sees each hot path whole (no call crosses a file boundary at run time).  Documented in tetherplan/kernels.py.

#pragma once

#include "common.hpp"

namespace {  // internal linkage: the compiler may inline and drop what one translation unit uses

// --- TOPP-RA (tetherplan/trajectory/topp.py documents the formulation) --------------------

constexpr double TOPP_TOL = 1e-9;

struct Line {
    double c0, c1;  // u bound c0 + c1·x
};

// The acceleration limits at one grid point as u >= lower, u <= upper (one per joint); returns the
// bound on x of the joints with q'_j = 0.
double stage_lines(const double *d1, const double *d2, const double *a, size_t ndof, Line *lower, Line *upper) {
    double x_hi = INF;
    for (size_t j = 0; j < ndof; ++j) {
        if (d1[j] != 0.0) {
            const double s = d1[j] > 0.0 ? 1.0 : -1.0;
            lower[j] = {-s * a[j] / d1[j], -d2[j] / d1[j]};
            upper[j] = {s * a[j] / d1[j], -d2[j] / d1[j]};
        } else {
            lower[j] = {-INF, 0.0};
            upper[j] = {INF, 0.0};
            if (d2[j] != 0.0) x_hi = std::min(x_hi, a[j] / std::fabs(d2[j]));
        }
    }
    return x_hi;
}

// Intersect [x_lo, x_hi] with every pair of bounds: lower_k(x) <= upper_m(x).
bool feasible_x(const std::vector<Line> &lower, const std::vector<Line> &upper, double &x_lo, double &x_hi) {
    for (const Line &l : lower) {
        if (l.c0 == -INF) continue;
        for (const Line &u : upper) {
            if (u.c0 == INF) continue;
            const double c = l.c1 - u.c1, d = l.c0 - u.c0;  // c·x + d <= 0
            if (c > 0.0)
                x_hi = std::min(x_hi, -d / c);
            else if (c < 0.0)
                x_lo = std::max(x_lo, -d / c);
            else if (d > TOPP_TOL)
                return false;
        }
    }
    return true;
}

// The largest s̈ the acceleration limits allow at x = ṡ².  Where x sits on a joint's own bound
// |q''_j| x = a_j (the backward pass put it there), rounding leaves a residual of either sign in
// a_j - |q''_j| x; divided by a nearly vanishing q'_j it became ±1e35 and stopped the path there.
// A residual within TOPP_TOL is no violation.
double u_max(const double *d1, const double *d2, double x, const double *a, size_t ndof) {
    double hi = INF;
    for (size_t j = 0; j < ndof; ++j) {
        if (d1[j] == 0.0) continue;
        double room = (d1[j] > 0.0 ? a[j] : -a[j]) - d2[j] * x;  // d1·u must stay within it
        if (std::fabs(room) <= TOPP_TOL) room = 0.0;
        hi = std::min(hi, room / d1[j]);
    }
    return hi;
}

// ṡ at the N+1 grid points s (empty: no profile), q' and q'' row-major (N+1)×ndof.
std::vector<double> topp_core(const double *s, size_t N, const double *D1, const double *D2, const double *v, const double *a, size_t ndof) {
    std::vector<double> lo(N + 1, 0.0), hi(N + 1, 0.0), d1_end(ndof);
    // Rows 0..n-1: the limits at s_i; n..2n-1: at s_{i+1} for the interval's u; 2n: reaching K_{i+1}.
    std::vector<Line> lower(2 * ndof + 1), upper(2 * ndof + 1);
    for (size_t i = N; i-- > 0;) {
        const double two_delta = 2.0 * (s[i + 1] - s[i]);
        for (size_t j = 0; j < ndof; ++j) d1_end[j] = D1[(i + 1) * ndof + j] + two_delta * D2[(i + 1) * ndof + j];
        double x_hi = stage_lines(D1 + i * ndof, D2 + i * ndof, a, ndof, lower.data(), upper.data());
        x_hi = std::min(x_hi, stage_lines(d1_end.data(), D2 + (i + 1) * ndof, a, ndof, lower.data() + ndof, upper.data() + ndof));
        for (size_t j = 0; j < ndof; ++j) {
            const double dq = D1[i * ndof + j];
            if (dq != 0.0) x_hi = std::min(x_hi, (v[j] / dq) * (v[j] / dq));
        }
        lower[2 * ndof] = {lo[i + 1] / two_delta, -1.0 / two_delta};
        upper[2 * ndof] = {hi[i + 1] / two_delta, -1.0 / two_delta};
        double x_lo = 0.0;
        if (!feasible_x(lower, upper, x_lo, x_hi) || x_lo > x_hi + TOPP_TOL) return {};
        lo[i] = x_lo, hi[i] = std::max(x_hi, x_lo);
    }
    if (lo[0] > TOPP_TOL) return {};
    std::vector<double> sd(N + 1, 0.0);
    double x = 0.0;
    for (size_t i = 0; i < N; ++i) {
        const double two_delta = 2.0 * (s[i + 1] - s[i]);
        for (size_t j = 0; j < ndof; ++j) d1_end[j] = D1[(i + 1) * ndof + j] + two_delta * D2[(i + 1) * ndof + j];
        double u = std::min(u_max(D1 + i * ndof, D2 + i * ndof, x, a, ndof), u_max(d1_end.data(), D2 + (i + 1) * ndof, x, a, ndof));
        u = std::min(u, (hi[i + 1] - x) / two_delta);
        x = std::min(std::max(x + two_delta * u, lo[i + 1]), hi[i + 1]);
        sd[i + 1] = std::sqrt(std::max(x, 0.0));
    }
    return sd;
}

std::optional<Out<double>> topp(Vec grid, Mat d1, Mat d2, Vec v, Vec a) {
    if (grid.shape(0) < 2) throw nb::value_error("topp: the grid needs two points at least");
    const size_t N = grid.shape(0) - 1, ndof = d1.shape(1);
    if (d1.shape(0) != N + 1 || d2.shape(0) != N + 1 || d2.shape(1) != ndof || v.shape(0) != ndof || a.shape(0) != ndof)
        throw nb::value_error("topp: q' and q'' need one row per grid point, the limits one value per joint");
    const std::vector<double> sd = topp_core(grid.data(), N, d1.data(), d2.data(), v.data(), a.data(), ndof);
    if (sd.empty()) return std::nullopt;
    auto out = make<double>({N + 1});
    std::copy(sd.begin(), sd.end(), out.data());
    return out;
}

// --- Blended paths and their timing (tetherplan/trajectory/geometry.py and parameterize.py) --

double norm(const double *x, size_t n) {
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i) sum += x[i] * x[i];
    return std::sqrt(sum);
}

double rounded(double x) { return std::nearbyint(x * 1e9) / 1e9; }  // np.round(x, 9)

// Lines and corner arcs through a piece's corners, by arc length (BlendedPath in geometry.py).
class Blend {
  public:
    Blend(const double *corners, size_t m, size_t dof, const double *deviations) : dof_(dof), end_(corners + (m - 1) * dof, corners + m * dof) {
        std::vector<double> units((m - 1) * dof), lengths(m - 1);
        for (size_t i = 0; i + 1 < m; ++i) {
            double *u = units.data() + i * dof;
            for (size_t j = 0; j < dof; ++j) u[j] = corners[(i + 1) * dof + j] - corners[i * dof + j];
            lengths[i] = norm(u, dof);
            for (size_t j = 0; j < dof; ++j) u[j] /= lengths[i];
        }
        std::vector<double> start(corners, corners + dof), arc_start(dof), gap(dof), bisector(dof), centre(dof), axis(dof);
        double s = 0.0;
        for (size_t i = 1; i + 1 < m; ++i) {
            const double *u_in = units.data() + (i - 1) * dof, *u_out = units.data() + i * dof, *c = corners + i * dof;
            double dot = 0.0;
            for (size_t j = 0; j < dof; ++j) dot += u_in[j] * u_out[j];
            const double turn = std::acos(std::clamp(dot, -1.0, 1.0)), half = turn / 2;
            const double reach = std::min({lengths[i - 1] / 2, lengths[i] / 2, deviations[i - 1] * std::sin(half) / (1 - std::cos(half))});
            const double radius = reach / std::tan(half);
            for (size_t j = 0; j < dof; ++j) arc_start[j] = c[j] - reach * u_in[j], gap[j] = arc_start[j] - start[j];
            add(s, 0, start.data(), u_in, u_in, 1.0);
            s += norm(gap.data(), dof);
            for (size_t j = 0; j < dof; ++j) bisector[j] = u_out[j] - u_in[j];
            const double b = norm(bisector.data(), dof);
            for (size_t j = 0; j < dof; ++j) centre[j] = c[j] + bisector[j] / b * radius / std::cos(half);
            for (size_t j = 0; j < dof; ++j) axis[j] = (arc_start[j] - centre[j]) / radius;
            add(s, 1, centre.data(), axis.data(), u_in, radius);
            s += radius * turn;
            for (size_t j = 0; j < dof; ++j) start[j] = c[j] + reach * u_out[j];
        }
        for (size_t j = 0; j < dof; ++j) gap[j] = end_[j] - start[j];
        const double *u_last = units.data() + (m - 2) * dof;
        add(s, 0, start.data(), u_last, u_last, 1.0);
        length_ = s + norm(gap.data(), dof);
    }

    double length() const { return length_; }

    // Where a line meets an arc, the end, and a few points inside every arc (parameterize._grid).
    std::vector<double> grid(double step, size_t min_grid, size_t max_grid, size_t arc_grid) const {
        const double count = std::ceil(length_ / step);
        const size_t n = static_cast<size_t>(std::clamp(count, static_cast<double>(min_grid), static_cast<double>(max_grid)));
        std::vector<double> g;
        linspace(0.0, length_, n + 1, g);
        g.insert(g.end(), s0_.begin(), s0_.end());
        g.push_back(length_);
        for (size_t k = 0; k < s0_.size(); ++k) {
            const double b = k + 1 < s0_.size() ? s0_[k + 1] : length_;
            if (kind_[k] == 1 && b > s0_[k]) linspace(s0_[k], b, arc_grid + 1, g);
        }
        std::sort(g.begin(), g.end());
        g.erase(std::unique(g.begin(), g.end()), g.end());
        std::vector<double> kept{g[0]};
        for (size_t i = 1; i < g.size(); ++i)
            if (g[i] - g[i - 1] > 1e-9) kept.push_back(g[i]);
        return kept;
    }

    // q (order 0), q' or q'' at arc length s.
    void eval(double s, int order, double *out) const {
        const size_t k = std::max<std::ptrdiff_t>(std::upper_bound(s0_.begin(), s0_.end(), s) - s0_.begin() - 1, 0);
        const double ds = s - s0_[k], r = radius_[k], angle = ds / r, cos = std::cos(angle), sin = std::sin(angle);
        const double *x = x_.data() + k * dof_, *y = y_.data() + k * dof_, *o = origin_.data() + k * dof_;
        const bool arc = kind_[k] == 1;
        for (size_t j = 0; j < dof_; ++j) {
            if (order == 0)
                out[j] = s >= length_ ? end_[j] : arc ? o[j] + r * (x[j] * cos + y[j] * sin) : o[j] + x[j] * ds;
            else if (order == 1)
                out[j] = arc ? -x[j] * sin + y[j] * cos : x[j];
            else
                out[j] = arc ? -(x[j] * cos + y[j] * sin) / r : 0.0;
        }
    }

  private:
    void add(double s0, int kind, const double *origin, const double *x, const double *y, double radius) {
        s0_.push_back(s0), kind_.push_back(kind), radius_.push_back(radius);
        origin_.insert(origin_.end(), origin, origin + dof_);
        x_.insert(x_.end(), x, x + dof_);
        y_.insert(y_.end(), y, y + dof_);
    }

    static void linspace(double a, double b, size_t n, std::vector<double> &out) {  // np.linspace, both ends
        const double step = (b - a) / static_cast<double>(n - 1);
        for (size_t i = 0; i + 1 < n; ++i) out.push_back(static_cast<double>(i) * step + a);
        out.push_back(b);
    }

    size_t dof_;
    std::vector<double> end_, s0_, origin_, x_, y_, radius_;
    std::vector<int> kind_;
    double length_ = 0.0;
};

// The time stretch that brings finite-difference velocities and accelerations of samples q (n×dof)
// within the limits (parameterize._finite_difference_ratio, without jerk).
double difference_ratio(const std::vector<double> &q, size_t n, size_t dof, double period, const double *v, const double *a) {
    double ratio = n < 2 ? 1.0 : 0.0, acc = 0.0;
    for (size_t j = 0; j < dof; ++j) {
        double dv = 0.0, da = 0.0;
        for (size_t i = 0; i + 1 < n; ++i) dv = std::max(dv, std::fabs(q[(i + 1) * dof + j] - q[i * dof + j]));
        for (size_t i = 0; i + 2 < n; ++i)
            da = std::max(da, std::fabs((q[(i + 2) * dof + j] - q[(i + 1) * dof + j]) - (q[(i + 1) * dof + j] - q[i * dof + j])));
        if (n >= 2) ratio = std::max(ratio, dv / period / v[j]);
        acc = std::max(acc, da / (period * period) / a[j]);
    }
    return n > 2 ? std::max(ratio, std::sqrt(acc)) : ratio;
}

// One rest-to-rest piece (parameterize.time_piece without a jerk limit): corners (m×dof) and a
// deviation per interior corner; TOPP-RA on the path's grid, sampled every period, stretched to a
// whole number of periods and until the samples' finite differences keep the limits.
std::optional<nb::tuple> time_piece(Mat corners, Vec deviations, Vec v, Vec a, double period, Vec grid_params, double margin) {
    const size_t m = corners.shape(0), dof = corners.shape(1);
    if (m < 2 || deviations.shape(0) != m - 2 || v.shape(0) != dof || a.shape(0) != dof || grid_params.shape(0) != 4 || !(period > 0.0))
        throw nb::value_error("time_piece: two corners at least, a deviation per interior corner, limits per joint, four grid parameters");
    const double *gp = grid_params.data();
    if (!(gp[0] > 0.0) || gp[1] < 1.0 || gp[2] < gp[1] || gp[3] < 1.0)
        throw nb::value_error("time_piece: grid = (step > 0, min >= 1, max >= min, per-arc intervals >= 1)");
    for (size_t i = 0; i < m * dof; ++i)
        if (!std::isfinite(corners.data()[i])) throw nb::value_error("time_piece: corners must be finite");
    for (size_t i = 0; i + 1 < m; ++i) {
        double step = 0.0;
        for (size_t j = 0; j < dof; ++j) step = std::max(step, std::fabs(corners.data()[(i + 1) * dof + j] - corners.data()[i * dof + j]));
        if (step == 0.0) throw nb::value_error("time_piece: two consecutive corners coincide");
    }
    const Blend path(corners.data(), m, dof, deviations.data());
    if (path.length() <= 1e-12) return std::nullopt;
    const std::vector<double> grid = path.grid(gp[0], static_cast<size_t>(gp[1]), static_cast<size_t>(gp[2]), static_cast<size_t>(gp[3]));
    const size_t G = grid.size();
    if (G < 2) return std::nullopt;  // shorter than the grid's 1e-9 resolution: no profile to find
    std::vector<double> d1(G * dof), d2(G * dof);
    for (size_t i = 0; i < G; ++i) path.eval(grid[i], 1, d1.data() + i * dof), path.eval(grid[i], 2, d2.data() + i * dof);
    const std::vector<double> sd = topp_core(grid.data(), G - 1, d1.data(), d2.data(), v.data(), a.data(), dof);
    if (sd.empty()) return std::nullopt;
    // The speed profile: constant s̈ on each interval, its times from the trapezoid rule.
    std::vector<double> u(G - 1), t(G, 0.0);
    for (size_t i = 0; i + 1 < G; ++i) {
        const double ds = grid[i + 1] - grid[i];
        u[i] = (sd[i + 1] * sd[i + 1] - sd[i] * sd[i]) / (2 * ds);
        t[i + 1] = t[i] + 2 * ds / std::max(sd[i + 1] + sd[i], 1e-12);
    }
    const double duration = t[G - 1];
    double stretch = 1.0;
    std::vector<double> q, s, s_dot, s_ddot;
    for (int attempt = 0; attempt < 8; ++attempt) {
        const size_t n = std::max<size_t>(1, static_cast<size_t>(std::ceil(duration * stretch / period - 1e-9)));
        stretch = static_cast<double>(n) * period / duration;
        q.assign((n + 1) * dof, 0.0), s.assign(n + 1, 0.0), s_dot.assign(n + 1, 0.0), s_ddot.assign(n + 1, 0.0);
        for (size_t k = 0; k <= n; ++k) {
            const double time = std::min(static_cast<double>(k) * period / stretch, duration);
            const size_t i = std::min<size_t>(std::max<std::ptrdiff_t>(std::upper_bound(t.begin(), t.end(), time) - t.begin() - 1, 0), G - 2);
            const double tau = time - t[i];
            s[k] = std::min(grid[i] + sd[i] * tau + 0.5 * u[i] * (tau * tau), grid[G - 1]);
            s_dot[k] = std::max(sd[i] + u[i] * tau, 0.0), s_ddot[k] = u[i];
            path.eval(s[k], 0, q.data() + k * dof);
            for (size_t j = 0; j < dof; ++j) q[k * dof + j] = rounded(q[k * dof + j]);
        }
        const double ratio = difference_ratio(q, n + 1, dof, period, v.data(), a.data());
        if (ratio <= 1.0) {
            auto T = make<double>({n + 1}), Q = make<double>({n + 1, dof}), Qd = make<double>({n + 1, dof}), Qdd = make<double>({n + 1, dof});
            std::vector<double> dq(dof), ddq(dof);
            for (size_t k = 0; k <= n; ++k) {
                T.data()[k] = static_cast<double>(k) * period;
                path.eval(s[k], 1, dq.data()), path.eval(s[k], 2, ddq.data());
                const double rate = s_dot[k] / stretch, accel = s_ddot[k] / (stretch * stretch);
                for (size_t j = 0; j < dof; ++j) {
                    const size_t at = k * dof + j;
                    Q.data()[at] = q[at];
                    Qd.data()[at] = k == 0 || k == n ? 0.0 : rounded(dq[j] * rate);
                    Qdd.data()[at] = rounded(ddq[j] * (rate * rate) + dq[j] * accel);
                }
            }
            return nb::make_tuple(T, Q, Qd, Qdd);
        }
        stretch *= ratio * (1 + margin);
    }
    return std::nullopt;
}

}  // namespace
