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

// The states 1..n of Q (n + 1 rows of the moving arm's joints) packed into ``out`` (the layout's rows, n columns) in
// bisection order, each with its tool pose (``poses`` + 16 k, or the one pose when ``pose_stride`` is 0): whether the
// balancer allows every one of them (``pack_column``).
bool pack_bisected(const Configuration &config, const CableLayout &layout, const double *Q, size_t n, const double *poses, size_t pose_stride,
                   const double *anchor, double *out) {
    const size_t d = config.dof();
    double q[MAX_Q];
    config.start(q);
    const auto order = bisection(n);
    bool hangs = true;
    for (size_t c = 0; c < n; ++c) {
        const size_t k = static_cast<size_t>(order[c]) + 1;
        config.set(q, Q + d * k);
        hangs = pack_column(out, n, c, q, poses + pose_stride * k, anchor, layout) && hangs;
    }
    return hangs;
}

// How finely a held-tool edge is checked and the cable's limits along it (Python: ``kernels.EdgeLimits``);
// a constraint that is off has an infinite limit.
struct EdgeLimits {
    double joint_step;            // the largest joint step between dense states [rad]
    double max_turn_deg;          // the largest turn of the cable's direction between them [deg]
    double bending_max_deg;       // θ_t
    double accumulation_max_deg;  // Γ_t
    double twist_max_deg;         // the twist limit
};

// Whether packed states collide: the bounds of a query's collision pairs and Coal's narrow phase on them (both or
// neither), for the checks that give a whole verdict.
struct Collider {
    const PairBounds *bounds;
    const NarrowPhase *narrow;

    Collider(const PairBounds *b, const NarrowPhase *n, size_t rows, const char *who) : bounds(b), narrow(n) {
        if (!b != !n) throw nb::value_error((std::string(who) + ": give both the bounds and the narrow phase, or neither").c_str());
        if (b && b->rows() > rows) throw nb::value_error((std::string(who) + ": the bounds need more rows than a packed state has").c_str());
        if (b) b->check_narrow(*n, who);
    }

    void require(const char *who) const {
        if (!bounds) throw nb::value_error((std::string(who) + ": built without the bounds and the narrow phase a verdict needs").c_str());
    }

    // Whether n packed states (one column each, rows n apart) are all free.
    bool free(const double *cols, size_t n) const { return bounds->free(cols, n, n, *narrow); }
};

// The tool held by one arm: what stays fixed while its edges and states are checked (the other
// arm's joints, the moving arm's chain ending at the tool, anchor, region, limits, cable
// layout, and the query's collision pairs), so that a check passes only the states.
class HeldTool {
  public:
    HeldTool(Vec q_full, size_t offset, const Chain &chain, Fixed<3> anchor, Fixed<4> region, const EdgeLimits &limits,
             const CableLayout &cable, const PairBounds *bounds, const NarrowPhase *narrow)
        : config_(q_full, offset, chain.dof(), "HeldTool"), chain_(chain), layout_(cable.for_robot(q_full.shape(0))),
          collider_(bounds, narrow, layout_.rows(), "HeldTool"), limits_(limits) {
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
        Edge e = evaluate(q1, q2, start, "HeldTool.motion");
        const size_t m = e.theta.size(), d = config_.dof();
        auto Q_out = make<double>({m, d});
        auto poses_out = make<double>({m, 4, 4});
        auto theta_out = make<double>({m});
        auto a_theta = make<double>({m});
        auto a_phi = make<double>({m});
        auto twist = make<double>({m});
        std::copy(e.Q.begin(), e.Q.end(), Q_out.data());
        std::copy(e.poses.begin(), e.poses.end(), poses_out.data());
        std::copy(e.theta.begin(), e.theta.end(), theta_out.data());
        std::copy(e.a_theta.begin(), e.a_theta.end(), a_theta.data());
        std::copy(e.a_phi.begin(), e.a_phi.end(), a_phi.data());
        std::copy(e.twist.begin(), e.twist.end(), twist.data());
        bool lengths_ok = true;
        auto out = columns(e, e.cable_ok && with_columns, lengths_ok);
        return nb::make_tuple(Q_out, poses_out, theta_out, a_theta, a_phi, twist, e.cable_ok, out, lengths_ok);
    }

    // The same edge's verdict, for OMPL's motion validator: (valid — the cable passes, the balancer allows every state
    // and none collides —, the accumulators at q2 as (A_Θ, A_φ, twist), the number of states after q1), without
    // ``motion``'s arrays.
    nb::tuple check(Vec q1, Vec q2, Fixed<3> start) const {
        collider_.require("HeldTool.check");
        Edge e = evaluate(q1, q2, start, "HeldTool.check");
        const size_t m = e.theta.size();
        bool valid = e.cable_ok;
        if (valid) {
            std::vector<double> cols(layout_.rows() * (m - 1));
            valid = pack_bisected(config_, layout_, e.Q.data(), m - 1, e.poses.data(), 16, anchor_, cols.data()) &&
                    collider_.free(cols.data(), m - 1);
        }
        return nb::make_tuple(valid, nb::make_tuple(e.a_theta[m - 1], e.a_phi[m - 1], e.twist[m - 1]), m - 1);
    }

    // One state's verdict: its cable passes (length in range, θ within θ_t) and it collides with nothing.
    bool state(Vec q_arm) const {
        config_.check(q_arm, "HeldTool.state");
        collider_.require("HeldTool.state");
        double pose[16], b[3], q[MAX_Q];
        chain_.pose(q_arm.data(), pose);
        const double theta = cable_one(pose, anchor_, b);
        config_.start(q);
        config_.set(q, q_arm.data());
        std::vector<double> col(layout_.rows());
        const bool hangs = pack_column(col.data(), 1, 0, q, pose, anchor_, layout_);
        return hangs && !(theta > limits_.bending_max_deg) && collider_.free(col.data(), 1);
    }

  private:
    struct Edge {
        std::vector<double> Q, poses, b, theta, a_theta, a_phi, twist;
        bool cable_ok = true;
    };

    Edge evaluate(Vec q1, Vec q2, Fixed<3> start, const char *who) const {
        config_.check(q1, who), config_.check(q2, who);
        const size_t d = config_.dof();
        const EdgeLimits &lim = limits_;
        const double *a1 = q1.data(), *a2 = q2.data();
        double span = 0.0;
        for (size_t i = 0; i < d; ++i) span = std::max(span, std::fabs(a2[i] - a1[i]));
        size_t n = std::max<size_t>(1, static_cast<size_t>(std::ceil(span / lim.joint_step)));
        Edge e;
        for (int attempt = 0; attempt < 6; ++attempt) {
            e.Q.assign(d * (n + 1), 0.0), e.poses.assign(16 * (n + 1), 0.0), e.b.assign(3 * (n + 1), 0.0), e.theta.assign(n + 1, 0.0);
            const double step = 1.0 / static_cast<double>(n);
            for (size_t k = 0; k <= n; ++k) {
                const double t = k == n ? 1.0 : static_cast<double>(k) * step;
                for (size_t i = 0; i < d; ++i) e.Q[d * k + i] = a1[i] + t * (a2[i] - a1[i]);
                chain_.pose(&e.Q[d * k], &e.poses[16 * k]);
                e.theta[k] = cable_one(&e.poses[16 * k], anchor_, &e.b[3 * k]);
            }
            const double turn = max_step_deg(e.b.data(), n + 1);
            if (turn <= lim.max_turn_deg) break;
            n = static_cast<size_t>(std::ceil(static_cast<double>(n) * turn / lim.max_turn_deg * 1.1));
        }
        const size_t m = e.theta.size();  // the last attempt's states (n may have grown after it)
        e.a_theta.resize(m), e.a_phi.resize(m), e.twist.resize(m);
        accumulate_into(e.b.data(), m, region_, start.data()[0], start.data()[1], e.a_theta.data(), e.a_phi.data());
        spin_into(e.poses.data(), m, start.data()[2], e.twist.data());
        for (size_t k = 0; k < m && e.cable_ok; ++k)
            e.cable_ok = !(e.theta[k] > lim.bending_max_deg || std::fabs(e.a_theta[k]) + std::fabs(e.a_phi[k]) > lim.accumulation_max_deg ||
                           std::fabs(e.twist[k]) > lim.twist_max_deg);
        return e;
    }

    // The states after q1 packed in bisection order (none unless ``packed``), and whether their cable lengths are in range.
    Out<double> columns(const Edge &e, bool packed, bool &lengths_ok) const {
        const size_t cols = packed ? e.theta.size() - 1 : 0;
        auto out = make<double>({layout_.rows(), cols});
        lengths_ok = pack_bisected(config_, layout_, e.Q.data(), cols, e.poses.data(), 16, anchor_, out.data());
        return out;
    }

    Configuration config_;
    Chain chain_;
    CableLayout layout_;
    Collider collider_;
    EdgeLimits limits_;
    double anchor_[3], region_[4];
};

// An arm moving without the tool (which rests, or is held by the other arm, at a pose that does
// not change during the motion): an edge densified and packed in one call, as ``HeldTool``.
class Transit {
  public:
    Transit(Vec q_full, size_t offset, size_t dof, Transform4 world_T_tool, Fixed<3> anchor, double joint_step, const CableLayout &cable,
            bool has_tool, const PairBounds *bounds, const NarrowPhase *narrow)
        : config_(q_full, offset, dof, "Transit"), layout_(cable.for_robot(q_full.shape(0))), collider_(bounds, narrow, layout_.rows(), "Transit"),
          step_(joint_step), has_tool_(has_tool) {
        if (!(step_ > 0.0)) throw nb::value_error("Transit: the joint step must be positive");
        std::copy(world_T_tool.data(), world_T_tool.data() + 16, tool_);
        std::copy(anchor.data(), anchor.data() + 3, anchor_);
    }

    // The edge q1 -> q2 at joint steps <= joint_step: its states (n+1, dof), the states after q1
    // packed in bisection order, and whether the cable length is in range (always, without a tool).
    nb::tuple motion(Vec q1, Vec q2) const {
        const std::vector<double> Q = interpolate(q1, q2, "Transit.motion");
        const size_t d = config_.dof(), n = Q.size() / d - 1;
        auto Q_out = make<double>({n + 1, d});
        std::copy(Q.begin(), Q.end(), Q_out.data());
        bool lengths_ok = true;
        auto out = columns(Q, lengths_ok);
        return nb::make_tuple(Q_out, out, lengths_ok);
    }

    // The same edge's verdict, for OMPL's motion validator: (valid — the balancer allows every state and none
    // collides —, the number of states after q1), without the states' array.
    nb::tuple check(Vec q1, Vec q2) const {
        collider_.require("Transit.check");
        const std::vector<double> Q = interpolate(q1, q2, "Transit.check");
        const size_t n = Q.size() / config_.dof() - 1;
        std::vector<double> cols(layout_.rows() * n);
        const bool hangs = pack_bisected(config_, layout_, Q.data(), n, tool_, 0, anchor_, cols.data());
        return nb::make_tuple((!has_tool_ || hangs) && collider_.free(cols.data(), n), n);
    }

  private:
    std::vector<double> interpolate(Vec q1, Vec q2, const char *who) const {
        config_.check(q1, who), config_.check(q2, who);
        const size_t d = config_.dof();
        const double *a1 = q1.data(), *a2 = q2.data();
        double span = 0.0;
        for (size_t i = 0; i < d; ++i) span = std::max(span, std::fabs(a2[i] - a1[i]));
        const size_t n = std::max<size_t>(1, static_cast<size_t>(std::ceil(span / step_)));
        std::vector<double> Q(d * (n + 1));
        const double step = 1.0 / static_cast<double>(n);
        for (size_t k = 0; k <= n; ++k) {
            const double t = k == n ? 1.0 : static_cast<double>(k) * step;
            for (size_t i = 0; i < d; ++i) Q[d * k + i] = a1[i] + t * (a2[i] - a1[i]);
        }
        return Q;
    }

    Out<double> columns(const std::vector<double> &Q, bool &lengths_ok) const {
        const size_t n = Q.size() / config_.dof() - 1;
        auto out = make<double>({layout_.rows(), n});
        const bool hangs = pack_bisected(config_, layout_, Q.data(), n, tool_, 0, anchor_, out.data());
        lengths_ok = !has_tool_ || hangs;  // without a tool no cable hangs from anything
        return out;
    }

    Configuration config_;
    CableLayout layout_;
    Collider collider_;
    double step_;
    bool has_tool_;
    double tool_[16], anchor_[3];
};

}  // namespace
