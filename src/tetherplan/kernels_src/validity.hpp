// Edges and states of one arm's motion, densified and packed in one call: the held tool and the transit.
//
// Part of the compiled kernels: _kernels.cpp includes every part into one translation unit, so the compiler
// sees each hot path whole (no call crosses a file boundary at run time).  Documented in tetherplan/kernels.py.

#pragma once

#include "common.hpp"

namespace {  // internal linkage: the compiler may inline and drop what one translation unit uses

Out<int64_t> bisection_order(size_t n) {
    auto out = make<int64_t>({n});
    const auto order = bisection(n);
    std::copy(order.begin(), order.end(), out.data());
    return out;
}

nb::tuple pack(Mat Q, Poses poses, In<int64_t, nb::ndim<1>> order, Fixed<3> anchor, const CableLayout &cable, bool has_tool) {
    const size_t n = order.shape(0), m = poses.shape(0);
    if (m != 1 && m != Q.shape(0)) throw nb::value_error("pack: poses must be one, or one per state");
    for (size_t c = 0; c < n; ++c)
        if (order.data()[c] < 0 || static_cast<size_t>(order.data()[c]) >= Q.shape(0)) throw nb::value_error("pack: order out of range");
    const CableLayout cl = cable.for_robot(Q.shape(1));
    auto out = make<double>({cl.rows(), n});
    auto ok = make<bool>({n});
    for (size_t c = 0; c < n; ++c) {
        const size_t k = static_cast<size_t>(order.data()[c]);
        const bool hangs = pack_column(out.data(), n, c, Q.data() + cl.nq * k, poses.data() + 16 * (m > 1 ? k : 0), anchor.data(), cl);
        ok.data()[c] = !has_tool || hangs;
    }
    return nb::make_tuple(out, ok);
}

// The robot's configuration with one arm's joints [offset, offset + dof) replaced: what stays
// fixed while that arm's edges and states are packed.
class Configuration {
  public:
    Configuration(Vec q_full, size_t offset, size_t dof, const char *who) : nq_(q_full.shape(0)), offset_(offset), dof_(dof) {
        if (nq_ > MAX_Q) throw nb::value_error((std::string(who) + ": the robot has more joints than the kernels' buffers hold (64)").c_str());
        if (dof == 0 || offset > nq_ || dof > nq_ - offset) throw nb::value_error((std::string(who) + ": the moving arm's joints must lie inside q_full").c_str());
        std::copy(q_full.data(), q_full.data() + nq_, q_);
    }
    size_t nq() const { return nq_; }
    size_t dof() const { return dof_; }
    // A stack copy of the configuration ready for ``set``.
    void start(double *buffer) const { std::copy(q_, q_ + nq_, buffer); }
    void set(double *buffer, const double *q_arm) const { std::copy(q_arm, q_arm + dof_, buffer + offset_); }
    void check(Vec q, const char *who) const {
        if (q.shape(0) != dof_) throw nb::value_error((std::string(who) + ": the joint vector must have one entry per joint of the moving arm").c_str());
    }

  private:
    size_t nq_, offset_, dof_;
    double q_[MAX_Q];
};

// How finely a held-tool edge is checked and the cable's limits along it (Python: ``kernels.EdgeLimits``);
// a constraint that is off has an infinite limit.
struct EdgeLimits {
    double joint_step;            // the largest joint step between dense states [rad]
    double max_turn_deg;          // the largest turn of the cable's direction between them [deg]
    double bending_max_deg;       // θ_t
    double accumulation_max_deg;  // Γ_t
    double twist_max_deg;         // the twist limit
};

// The tool held by one arm: what stays fixed while its edges and states are checked (the other
// arm's joints, the moving arm's chain ending at the tool, anchor, region, limits, cable
// layout, and the bounds of the query's collision pairs), so that a check passes only the states.
class HeldTool {
  public:
    HeldTool(Vec q_full, size_t offset, const Chain &chain, Fixed<3> anchor, Fixed<4> region, const EdgeLimits &limits,
             const CableLayout &cable, const PairBounds *bounds)
        : config_(q_full, offset, chain.dof(), "HeldTool"), chain_(chain), layout_(cable.for_robot(q_full.shape(0))), bounds_(bounds),
          limits_(limits) {
        if (bounds && bounds->rows() > layout_.rows()) throw nb::value_error("HeldTool: the bounds need more rows than a packed state has");
        if (!(limits.joint_step > 0.0) || !(limits.max_turn_deg > 0.0)) throw nb::value_error("HeldTool: the joint step and the cable turn must be positive");
        std::copy(anchor.data(), anchor.data() + 3, anchor_);
        std::copy(region.data(), region.data() + 4, region_);
    }

    EdgeLimits limits() const { return limits_; }

    // The edge q1 -> q2: dense states (joint steps <= joint_step, refined up to five times until
    // consecutive cable directions turn <= max_turn_deg), tool poses, θ, the accumulators from
    // ``start`` = (A_Θ, A_φ, twist), the cable verdict (θ, Γ and |twist| within their limits), and — when
    // the cable passes and ``with_columns`` — the states after q1 packed in bisection order and
    // whether their cable lengths are in range.
    nb::tuple motion(Vec q1, Vec q2, Fixed<3> start, bool with_columns) const {
        config_.check(q1, "HeldTool.motion"), config_.check(q2, "HeldTool.motion");
        const size_t d = config_.dof();
        const EdgeLimits &lim = limits_;
        const double *a1 = q1.data(), *a2 = q2.data();
        double span = 0.0;
        for (size_t i = 0; i < d; ++i) span = std::max(span, std::fabs(a2[i] - a1[i]));
        size_t n = std::max<size_t>(1, static_cast<size_t>(std::ceil(span / lim.joint_step)));
        std::vector<double> Q, poses, b, theta;
        for (int attempt = 0; attempt < 6; ++attempt) {
            Q.assign(d * (n + 1), 0.0), poses.assign(16 * (n + 1), 0.0), b.assign(3 * (n + 1), 0.0), theta.assign(n + 1, 0.0);
            const double step = 1.0 / static_cast<double>(n);
            for (size_t k = 0; k <= n; ++k) {
                const double t = k == n ? 1.0 : static_cast<double>(k) * step;
                for (size_t i = 0; i < d; ++i) Q[d * k + i] = a1[i] + t * (a2[i] - a1[i]);
                chain_.pose(&Q[d * k], &poses[16 * k]);
                theta[k] = cable_one(&poses[16 * k], anchor_, &b[3 * k]);
            }
            const double turn = max_step_deg(b.data(), n + 1);
            if (turn <= lim.max_turn_deg) break;
            n = static_cast<size_t>(std::ceil(static_cast<double>(n) * turn / lim.max_turn_deg * 1.1));
        }
        const size_t m = theta.size();  // the last attempt's states (n may have grown after it)
        auto Q_out = make<double>({m, d});
        auto poses_out = make<double>({m, 4, 4});
        auto theta_out = make<double>({m});
        auto a_theta = make<double>({m});
        auto a_phi = make<double>({m});
        std::copy(Q.begin(), Q.end(), Q_out.data());
        std::copy(poses.begin(), poses.end(), poses_out.data());
        std::copy(theta.begin(), theta.end(), theta_out.data());
        auto twist = make<double>({m});
        accumulate_into(b.data(), m, region_, start.data()[0], start.data()[1], a_theta.data(), a_phi.data());
        spin_into(poses.data(), m, start.data()[2], twist.data());
        bool cable_ok = true;
        for (size_t k = 0; k < m && cable_ok; ++k)
            cable_ok = !(theta[k] > lim.bending_max_deg || std::fabs(a_theta.data()[k]) + std::fabs(a_phi.data()[k]) > lim.accumulation_max_deg ||
                         std::fabs(twist.data()[k]) > lim.twist_max_deg);
        const size_t cols = cable_ok && with_columns ? m - 1 : 0;
        auto out = make<double>({layout_.rows(), cols});
        bool lengths_ok = true;
        double q[MAX_Q];
        config_.start(q);
        const auto order = bisection(cols);
        for (size_t c = 0; c < cols; ++c) {
            const size_t k = static_cast<size_t>(order[c]) + 1;
            config_.set(q, &Q[d * k]);
            lengths_ok = pack_column(out.data(), cols, c, q, &poses[16 * k], anchor_, layout_) && lengths_ok;
        }
        return nb::make_tuple(Q_out, poses_out, theta_out, a_theta, a_phi, twist, cable_ok, out, lengths_ok);
    }

    // One state: its packed column, whether its cable passes (length in range, θ within θ_t), and
    // (with bounds) the pairs that may collide in it.
    nb::tuple state(Vec q_arm) const {
        config_.check(q_arm, "HeldTool.state");
        double pose[16], b[3], q[MAX_Q];
        chain_.pose(q_arm.data(), pose);
        const double theta = cable_one(pose, anchor_, b);
        config_.start(q);
        config_.set(q, q_arm.data());
        auto out = make<double>({layout_.rows(), 1});
        const bool hangs = pack_column(out.data(), 1, 0, q, pose, anchor_, layout_);
        nb::object active = bounds_ ? nb::cast(bounds_->overlapping_raw(out.data(), 1, 1)) : nb::none();
        return nb::make_tuple(out, hangs && !(theta > limits_.bending_max_deg), active);
    }

  private:
    Configuration config_;
    Chain chain_;
    CableLayout layout_;
    const PairBounds *bounds_;
    EdgeLimits limits_;
    double anchor_[3], region_[4];
};

// An arm moving without the tool (which rests, or is held by the other arm, at a pose that does
// not change during the motion): an edge densified and packed in one call, as ``HeldTool``.
class Transit {
  public:
    Transit(Vec q_full, size_t offset, size_t dof, Transform4 world_T_tool, Fixed<3> anchor, double joint_step, const CableLayout &cable,
            bool has_tool)
        : config_(q_full, offset, dof, "Transit"), layout_(cable.for_robot(q_full.shape(0))), step_(joint_step), has_tool_(has_tool) {
        if (!(step_ > 0.0)) throw nb::value_error("Transit: the joint step must be positive");
        std::copy(world_T_tool.data(), world_T_tool.data() + 16, tool_);
        std::copy(anchor.data(), anchor.data() + 3, anchor_);
    }

    // The edge q1 -> q2 at joint steps <= joint_step: its states (n+1, dof), the states after q1
    // packed in bisection order, and whether the cable length is in range (always, without a tool).
    nb::tuple motion(Vec q1, Vec q2) const {
        config_.check(q1, "Transit.motion"), config_.check(q2, "Transit.motion");
        const size_t d = config_.dof();
        const double *a1 = q1.data(), *a2 = q2.data();
        double span = 0.0;
        for (size_t i = 0; i < d; ++i) span = std::max(span, std::fabs(a2[i] - a1[i]));
        const size_t n = std::max<size_t>(1, static_cast<size_t>(std::ceil(span / step_)));
        auto Q = make<double>({n + 1, d});
        const double step = 1.0 / static_cast<double>(n);
        for (size_t k = 0; k <= n; ++k) {
            const double t = k == n ? 1.0 : static_cast<double>(k) * step;
            for (size_t i = 0; i < d; ++i) Q.data()[d * k + i] = a1[i] + t * (a2[i] - a1[i]);
        }
        auto out = make<double>({layout_.rows(), n});
        double q[MAX_Q];
        config_.start(q);
        const auto order = bisection(n);
        bool lengths_ok = true;
        for (size_t c = 0; c < n; ++c) {
            const size_t k = static_cast<size_t>(order[c]) + 1;
            config_.set(q, Q.data() + d * k);
            const bool hangs = pack_column(out.data(), n, c, q, tool_, anchor_, layout_);
            lengths_ok = lengths_ok && (!has_tool_ || hangs);
        }
        return nb::make_tuple(Q, out, lengths_ok);
    }

  private:
    Configuration config_;
    CableLayout layout_;
    double step_;
    bool has_tool_;
    double tool_[16], anchor_[3];
};

}  // namespace
