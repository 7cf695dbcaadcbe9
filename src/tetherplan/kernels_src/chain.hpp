// One arm's serial chain as the URDF gives it: forward kinematics, numeric IK, and choosing among IK solutions.
//
// Part of the compiled kernels: _kernels.cpp includes every part into one translation unit, so the compiler
// sees each hot path whole (no call crosses a file boundary at run time).  Documented in tetherplan/kernels.py.

#pragma once

#include "common.hpp"

namespace {  // internal linkage: the compiler may inline and drop what one translation unit uses

// --- one arm's kinematics -----------------------------------------------------------------

// A serial chain read from a URDF (tetherplan/cell/robot.py builds it from Pinocchio's model):
// per joint its placement in the previous joint's frame (the first's in the root's), its unit
// axis and kind (revolute 0, prismatic 1); the root's pose in the world and the pose of the frame
// x (a TCP, a held tool) in the last joint's frame.  world_T_x = world_T_root · Π_j placement_j ·
// motion_j(q_j) · last_T_x, for any number of joints.
class Chain {
    static constexpr size_t STALL = 10;  // numeric IK: steps between two checks of its progress

  public:
    Chain(Poses placements, Dirs axes, In<int64_t, nb::ndim<1>> kinds, Transform4 world_T_root, Transform4 last_T_x)
        : root_(from_matrix(world_T_root.data())), tip_(from_matrix(last_T_x.data())) {
        const size_t n = placements.shape(0);
        if (n == 0 || axes.shape(0) != n || kinds.shape(0) != n) throw nb::value_error("Chain: one placement, axis and kind per joint, at least one joint");
        if (n > MAX_Q) throw nb::value_error("Chain: more joints than the kernels' buffers hold (64)");
        for (size_t j = 0; j < n; ++j) {
            const int64_t kind = kinds.data()[j];
            const double *u = axes.data() + 3 * j;
            if (kind < 0 || kind > 1) throw nb::value_error("Chain: a joint's kind is revolute 0 or prismatic 1");
            if (std::fabs(u[0] * u[0] + u[1] * u[1] + u[2] * u[2] - 1.0) > 1e-9) throw nb::value_error("Chain: a joint's axis must be a unit vector");
            placement_.push_back(from_matrix(placements.data() + 16 * j));
            kind_.push_back(static_cast<int>(kind));
            axis_.insert(axis_.end(), u, u + 3);
            int principal = -1;
            for (int r = 0; r < 3; ++r)
                if (u[r] == 1.0 && u[(r + 1) % 3] == 0.0 && u[(r + 2) % 3] == 0.0) principal = r;
            principal_.push_back(principal);
        }
    }

    size_t dof() const { return kind_.size(); }

    Out<bool> revolute_joints() const {
        auto out = make<bool>({dof()});
        for (size_t j = 0; j < dof(); ++j) out.data()[j] = kind_[j] == 0;
        return out;
    }

    // The same chain ending at another frame of its last joint.
    Chain with_tip(Transform4 last_T_x) const {
        Chain c = *this;
        c.tip_ = from_matrix(last_T_x.data());
        return c;
    }

    void pose(const double *q, double *out) const {
        const Rigid T = frames(q, nullptr);
        for (int r = 0; r < 3; ++r) {
            for (int k = 0; k < 3; ++k) out[4 * r + k] = T.R[3 * r + k];
            out[4 * r + 3] = T.p[r];
        }
        out[12] = 0.0, out[13] = 0.0, out[14] = 0.0, out[15] = 1.0;
    }

    // world_T_x (N,4,4) for configurations (N, dof).
    Out<double> fk(Mat q) const {
        if (q.shape(1) != dof()) throw nb::value_error("Chain.fk: q must have one column per joint of the chain");
        const size_t n = q.shape(0), d = dof();
        auto out = make<double>({n, 4, 4});
        for (size_t k = 0; k < n; ++k) pose(q.data() + d * k, out.data() + 16 * k);
        return out;
    }

    // Numeric IK: from each seed (N, S, dof) of each target (N,4,4), damped least squares on the
    // pose error (position; rotation as the axis-angle of target·currentᵀ, both in the world),
    // each step clamped to [lower, upper] and to ``max_step`` rad per joint; (N, S, dof) with the
    // converged configurations (both errors <= tolerance) and NaN rows for seeds that did not.
    Out<double> ik(Poses targets, In<double, nb::ndim<3>> seeds, Vec lower, Vec upper, size_t iterations, double tolerance,
                   double damping, double max_step, size_t threads) const {
        const size_t n = targets.shape(0), s = seeds.shape(1), d = dof();
        if (seeds.shape(0) != n || seeds.shape(2) != d) throw nb::value_error("Chain.ik: seeds must be (targets, seeds, dof)");
        if (lower.shape(0) != d || upper.shape(0) != d) throw nb::value_error("Chain.ik: one lower and upper limit per joint");
        for (size_t j = 0; j < d; ++j)
            if (!(lower.data()[j] <= upper.data()[j])) throw nb::value_error("Chain.ik: every lower limit must be at most its upper limit");
        auto out = make<double>({n, s, d});
        double *result = out.data();
        const double *T = targets.data(), *S = seeds.data(), *lo = lower.data(), *hi = upper.data();
        auto work = [&](size_t first, size_t last) {
            for (size_t t = first; t < last; ++t) {
                const Rigid target = from_matrix(T + 16 * t);
                for (size_t k = 0; k < s; ++k) {
                    double *q = result + d * (s * t + k);
                    std::copy(S + d * (s * t + k), S + d * (s * t + k + 1), q);
                    for (size_t j = 0; j < d; ++j) q[j] = std::clamp(q[j], lo[j], hi[j]);
                    if (!solve(target, q, lo, hi, iterations, tolerance, damping, max_step)) std::fill(q, q + d, std::numeric_limits<double>::quiet_NaN());
                }
            }
        };
        // The targets are independent: split over ``threads`` (the same results whatever their number);
        // a thread that cannot start leaves its share to this one.
        const size_t parts = std::clamp<size_t>(n / 16, 1, std::max<size_t>(threads, 1));
        {
            nb::gil_scoped_release release;
            std::vector<std::thread> pool;
            pool.reserve(parts);  // no reallocation (and no exception) once a thread runs
            size_t started = 1;
            try {
                for (; started < parts; ++started) pool.emplace_back(work, n * started / parts, n * (started + 1) / parts);
            } catch (const std::system_error &) {
            }
            work(0, n / parts);
            work(n * started / parts, n);
            for (auto &thread : pool) thread.join();
        }
        return out;
    }

  private:
    // The tip's world pose; with ``joints``, also each joint's frame after its placement (where its
    // axis is fixed: what the IK's Jacobian needs).
    Rigid frames(const double *q, Rigid *joints) const {
        Rigid T = root_;
        for (size_t j = 0; j < kind_.size(); ++j) {
            T = compose(T, placement_[j]);
            if (joints) joints[j] = T;
            const double *u = &axis_[3 * j];
            if (kind_[j] == 1) {
                for (int r = 0; r < 3; ++r) T.p[r] += q[j] * (T.R[3 * r] * u[0] + T.R[3 * r + 1] * u[1] + T.R[3 * r + 2] * u[2]);
            } else {
                T = principal_[j] >= 0 ? turn_about(T, principal_[j], q[j]) : compose(T, revolute(u, q[j]));
            }
        }
        return compose(T, tip_);
    }

    // e = (p_target − p, log(R_target·Rᵀ)) in the world; returns max(|e_p|, |e_r|).
    static double pose_error(const Rigid &target, const Rigid &x, double *e) {
        for (int r = 0; r < 3; ++r) e[r] = target.p[r] - x.p[r];
        double M[9];  // target.R · x.Rᵀ
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c)
                M[3 * r + c] = target.R[3 * r] * x.R[3 * c] + target.R[3 * r + 1] * x.R[3 * c + 1] + target.R[3 * r + 2] * x.R[3 * c + 2];
        const double w[3] = {M[7] - M[5], M[2] - M[6], M[3] - M[1]};  // 2 sin(angle) · axis
        const double sin2 = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]), cos2 = M[0] + M[4] + M[8] - 1.0;
        const double angle = std::atan2(sin2, cos2);
        if (sin2 > 1e-12) {
            for (int r = 0; r < 3; ++r) e[3 + r] = angle * w[r] / sin2;
        } else if (cos2 > 0.0) {
            for (int r = 0; r < 3; ++r) e[3 + r] = 0.5 * w[r];
        } else {  // a half turn: the axis is the column of M + I with the largest norm
            int best = 0;
            for (int c = 1; c < 3; ++c)
                if (M[4 * c] > M[4 * best]) best = c;
            double a[3] = {M[best], M[3 + best], M[6 + best]};
            a[best] += 1.0;
            const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
            for (int r = 0; r < 3; ++r) e[3 + r] = M_PI * a[r] / na;
        }
        const double ep = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), er = std::sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5]);
        return std::max(ep, er);
    }

    bool solve(const Rigid &target, double *q, const double *lower, const double *upper, size_t iterations, double tolerance,
               double damping, double max_step) const {
        const size_t d = dof();
        std::vector<Rigid> joints(d);
        std::vector<double> J(6 * d), dq(d);
        double e[6], checkpoint = INF;
        for (size_t it = 0; it < iterations; ++it) {
            const Rigid x = frames(q, joints.data());
            const double err = pose_error(target, x, e);
            if (err <= tolerance) return true;
            // A start that converges more than halves its error every few steps; one that has not
            // gained 10 % in STALL steps is in a local minimum or against a limit: given up.
            if (it % STALL == 0) {
                if (err > 0.9 * checkpoint) return false;
                checkpoint = err;
            }
            for (size_t j = 0; j < d; ++j) {  // the geometric Jacobian's column j: (linear; angular)
                const double *u = &axis_[3 * j];
                const Rigid &F = joints[j];
                double z[3];
                for (int r = 0; r < 3; ++r) z[r] = F.R[3 * r] * u[0] + F.R[3 * r + 1] * u[1] + F.R[3 * r + 2] * u[2];
                if (kind_[j] == 1) {
                    for (int r = 0; r < 3; ++r) J[r * d + j] = z[r], J[(3 + r) * d + j] = 0.0;
                } else {
                    const double v[3] = {x.p[0] - F.p[0], x.p[1] - F.p[1], x.p[2] - F.p[2]};
                    J[0 * d + j] = z[1] * v[2] - z[2] * v[1], J[1 * d + j] = z[2] * v[0] - z[0] * v[2], J[2 * d + j] = z[0] * v[1] - z[1] * v[0];
                    for (int r = 0; r < 3; ++r) J[(3 + r) * d + j] = z[r];
                }
            }
            // (J Jᵀ + λ² I) y = e by Cholesky, then dq = Jᵀ y; λ shrinks near the solution.
            const double lambda2 = std::max(1e-12, damping * damping * std::min(1.0, err));
            double A[36], y[6];
            for (int r = 0; r < 6; ++r)
                for (int c = 0; c <= r; ++c) {
                    double sum = r == c ? lambda2 : 0.0;
                    for (size_t j = 0; j < d; ++j) sum += J[r * d + j] * J[c * d + j];
                    A[6 * r + c] = sum;
                }
            if (!cholesky_solve(A, e, y)) return false;
            double biggest = 0.0;
            for (size_t j = 0; j < d; ++j) {
                dq[j] = 0.0;
                for (int r = 0; r < 6; ++r) dq[j] += J[r * d + j] * y[r];
                biggest = std::max(biggest, std::fabs(dq[j]));
            }
            const double scale = biggest > max_step ? max_step / biggest : 1.0;
            for (size_t j = 0; j < d; ++j) q[j] = std::clamp(q[j] + scale * dq[j], lower[j], upper[j]);
        }
        return pose_error(target, frames(q, joints.data()), e) <= tolerance;
    }

    // A y = b for the symmetric positive definite 6×6 A (its lower triangle); false if it is not.
    static bool cholesky_solve(double *A, const double *b, double *y) {
        for (int c = 0; c < 6; ++c) {
            double diag = A[6 * c + c];
            for (int k = 0; k < c; ++k) diag -= A[6 * c + k] * A[6 * c + k];
            if (!(diag > 0.0)) return false;
            A[6 * c + c] = std::sqrt(diag);
            for (int r = c + 1; r < 6; ++r) {
                double sum = A[6 * r + c];
                for (int k = 0; k < c; ++k) sum -= A[6 * r + k] * A[6 * c + k];
                A[6 * r + c] = sum / A[6 * c + c];
            }
        }
        for (int r = 0; r < 6; ++r) {
            double sum = b[r];
            for (int k = 0; k < r; ++k) sum -= A[6 * r + k] * y[k];
            y[r] = sum / A[6 * r + r];
        }
        for (int r = 5; r >= 0; --r) {
            double sum = y[r];
            for (int k = r + 1; k < 6; ++k) sum -= A[6 * k + r] * y[k];
            y[r] = sum / A[6 * r + r];
        }
        return true;
    }

    std::vector<Rigid> placement_;
    std::vector<int> kind_, principal_;  // principal: 0, 1, 2 when the axis is x, y or z; -1 otherwise
    std::vector<double> axis_;
    Rigid root_, tip_;
};


// One pose's solutions (B, J), NaN rows missing: each periodic joint shifted by 2πk (k = −2..2) to
// the equivalent inside its limits nearest the seed (the first such k on a tie; other joints kept
// as they are, if inside); a solution is kept when every joint has one and no earlier valid one lies
// within ``same`` rad of it; the kept ones are written nearest the seed first (a stable sort on the
// Euclidean distance).
size_t ik_select_one(const double *raw, size_t B, size_t J, const double *seed, const double *lo, const double *hi, const bool *periodic,
                     double same, double *out) {
    std::vector<double> best(B * J);
    std::vector<char> valid(B);
    for (size_t b = 0; b < B; ++b) {
        valid[b] = true;
        for (size_t j = 0; j < J; ++j) {
            const double r = raw[J * b + j];
            double cost = INF;
            best[J * b + j] = periodic[j] ? r + TWO_PI * -2.0 : r;
            bool any = false;
            for (int k = periodic[j] ? -2 : 0; k <= (periodic[j] ? 2 : 0); ++k) {
                const double c = r + TWO_PI * k;
                if (c >= lo[j] && c <= hi[j]) {
                    any = true;
                    if (std::abs(c - seed[j]) < cost) cost = std::abs(c - seed[j]), best[J * b + j] = c;
                }
            }
            valid[b] = valid[b] && std::isfinite(r) && any;
        }
    }
    std::vector<std::pair<double, size_t>> kept;
    for (size_t b = 0; b < B; ++b) {
        if (!valid[b]) continue;
        bool duplicate = false;
        for (size_t c = 0; c < b && !duplicate; ++c) {
            if (!valid[c]) continue;
            double gap = 0.0;
            for (size_t j = 0; j < J; ++j) gap = std::max(gap, std::abs(best[J * b + j] - best[J * c + j]));
            duplicate = gap < same;
        }
        if (duplicate) continue;
        double d2 = 0.0;
        for (size_t j = 0; j < J; ++j) d2 += (best[J * b + j] - seed[j]) * (best[J * b + j] - seed[j]);
        kept.emplace_back(std::sqrt(d2), b);
    }
    std::stable_sort(kept.begin(), kept.end(), [](const auto &x, const auto &y) { return x.first < y.first; });
    for (size_t i = 0; i < kept.size(); ++i) std::copy(&best[J * kept[i].second], &best[J * kept[i].second] + J, out + J * i);
    return kept.size();
}

nb::tuple ik_select(In<double, nb::ndim<3>> raw, Mat seeds, Vec lower, Vec upper, std::optional<In<bool, nb::ndim<1>>> periodic, double same) {
    const size_t n = raw.shape(0), B = raw.shape(1), J = raw.shape(2);
    if (seeds.shape(0) != n || seeds.shape(1) != J) throw nb::value_error("ik_select: one seed per pose, one entry per joint");
    if (lower.shape(0) != J || upper.shape(0) != J) throw nb::value_error("ik_select: one lower and upper limit per joint");
    if (periodic && periodic->shape(0) != J) throw nb::value_error("ik_select: one periodic flag per joint");
    std::unique_ptr<bool[]> all(new bool[J]);
    std::fill(all.get(), all.get() + J, true);
    const bool *flags = periodic ? periodic->data() : all.get();
    auto out = make<double>({n, B, J});
    auto count = make<int64_t>({n});
    std::fill(out.data(), out.data() + B * J * n, std::numeric_limits<double>::quiet_NaN());
    for (size_t k = 0; k < n; ++k)
        count.data()[k] = static_cast<int64_t>(
            ik_select_one(raw.data() + B * J * k, B, J, seeds.data() + J * k, lower.data(), upper.data(), flags, same, out.data() + B * J * k));
    return nb::make_tuple(out, count);
}

}  // namespace
