// The compiled hot paths of state and motion validation and of time parameterization.
//
// One implementation of each definition, used by the planner, `tetherplan check` and the tests
// (tests/reference.py holds the NumPy readings they are tested against); documented in
// tetherplan/kernels.py and docs/method.md.  Angles are degrees at this module's surface,
// lengths metres.  Built by scikit-build-core with nanobind when the package is installed.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>

namespace nb = nanobind;
using namespace nb::literals;

namespace {

// Inputs with their shapes fixed where the definitions fix them: nanobind refuses (TypeError)
// anything else, so no kernel reads past a buffer.
template <typename T, typename... Dims>
using In = nb::ndarray<const T, nb::c_contig, nb::device::cpu, Dims...>;
using Vec = In<double, nb::ndim<1>>;
using Mat = In<double, nb::ndim<2>>;
template <ssize_t... S>
using Fixed = In<double, nb::shape<S...>>;
using Dirs = Fixed<-1, 3>;    // N unit directions
using Poses = Fixed<-1, 4, 4>;
using Rotations = Fixed<-1, 3, 3>;
using Transform4 = Fixed<4, 4>;
template <typename T>
using Out = nb::ndarray<nb::numpy, T>;

constexpr double DEG = 180.0 / M_PI;
constexpr double TWO_PI = 2.0 * M_PI;
constexpr double INF = std::numeric_limits<double>::infinity();

// A NumPy array that owns a fresh buffer of the given shape.
template <typename T>
Out<T> make(std::initializer_list<size_t> shape) {
    size_t n = 1;
    for (size_t s : shape) n *= s;
    T *data = new T[std::max<size_t>(n, 1)];
    nb::capsule owner(data, [](void *p) noexcept { delete[] static_cast<T *>(p); });
    return Out<T>(data, shape.size(), shape.begin(), owner);
}

double acos_deg(double c) { return std::acos(std::clamp(c, -1.0, 1.0)) * DEG; }  // NaN stays NaN, as np.clip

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

struct CableLayout {
    double exempt, piece, min_len, max_len, sag;  // sag: w / 2F [1/m], the cable's weight over twice its tension
    double stiff, cos_exit;                      // stiff: sqrt(EI / F) [m]; cos_exit: cos of the eyelet's widest exit angle
    size_t pieces, nq;                           // nq: the robot's configuration entries, ahead of the tool's
    size_t rows() const { return nq + 7 + 7 * pieces; }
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
// flyer, and the cable pieces spread evenly over the cable from the strain relief's end (``exempt``
// along z_t from the connection point, where the real cable leaves it) to the anchor.  The cable
// sags below its chord, as a taut string of weight w per metre under tension F does: by
// sag·cosα·s·(span − s) at s along it, in the vertical plane through the chord (cosα its horizontal
// share); each piece runs between its ends on that curve.  Returns whether the balancer allows the
// pose: the hanging pay-out within [min_len, max_len] (the stops less their margin), the chord within
// the exit cone (cos χ >= cos_exit) and the connection point below the eyelet.
bool pack_column(double *out, size_t n, size_t c, const double *q, const double *T, const double *anchor, const CableLayout &cl) {
    auto at = [&](size_t row) -> double & { return out[row * n + c]; };
    const size_t nq = cl.nq;
    for (size_t i = 0; i < nq; ++i) at(i) = q[i];
    for (size_t i = 0; i < 3; ++i) at(nq + i) = T[4 * i + 3];
    double quat[4];
    quat_one(T, 4, quat);
    for (size_t i = 0; i < 4; ++i) at(nq + 3 + i) = quat[i];
    const double e0 = T[3] + cl.exempt * T[2], e1 = T[7] + cl.exempt * T[6], e2 = T[11] + cl.exempt * T[10];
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
    const double denom = static_cast<double>(std::max<size_t>(cl.pieces - 1, 1));
    for (size_t p = 0; p < cl.pieces; ++p) {
        const double along = (usable - cl.piece) * (static_cast<double>(p) / denom) + cl.piece / 2;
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
    const double cos_psi = T[2] * b0 + T[6] * b1 + T[10] * b2;
    const double paid = payout(cl.exempt, span, cos_psi, b2, cos_a, cl.sag, cl.stiff);
    return cl.min_len <= paid && paid <= cl.max_len && b2 >= cl.cos_exit && T[11] < anchor[2];
}

CableLayout layout(const double *params, size_t pieces, size_t nq) {
    if (nq > MAX_Q) throw nb::value_error("the robot has more joints than the kernels' buffers hold (64)");
    return {params[4], params[5], params[6], params[7], params[8], params[9], params[10], pieces, nq};
}

// --- bounding the collision model over a batch of states ---------------------------------

struct Rigid {
    double R[9], p[3];  // world_T_x, R row-major
};

Rigid compose(const Rigid &a, const Rigid &b) {
    Rigid c;
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) c.R[3 * r + k] = a.R[3 * r] * b.R[k] + a.R[3 * r + 1] * b.R[3 + k] + a.R[3 * r + 2] * b.R[6 + k];
        c.p[r] = a.R[3 * r] * b.p[0] + a.R[3 * r + 1] * b.p[1] + a.R[3 * r + 2] * b.p[2] + a.p[r];
    }
    return c;
}

Rigid from_matrix(const double *T) {
    Rigid x;
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) x.R[3 * r + k] = T[4 * r + k];
        x.p[r] = T[4 * r + 3];
    }
    return x;
}

// A revolute joint's motion: angle q about the unit axis u (Rodrigues).
Rigid revolute(const double *u, double q) {
    const double c = std::cos(q), s = std::sin(q), v = 1.0 - c;
    Rigid x{{c + u[0] * u[0] * v, u[0] * u[1] * v - u[2] * s, u[0] * u[2] * v + u[1] * s,
             u[1] * u[0] * v + u[2] * s, c + u[1] * u[1] * v, u[1] * u[2] * v - u[0] * s,
             u[2] * u[0] * v - u[1] * s, u[2] * u[1] * v + u[0] * s, c + u[2] * u[2] * v},
            {0.0, 0.0, 0.0}};
    return x;
}

// A free flyer's motion from (x, y, z, qx, qy, qz, qw), the quaternion normalized first.
Rigid free_flyer(const double *q, size_t stride) {
    double x = q[3 * stride], y = q[4 * stride], z = q[5 * stride], w = q[6 * stride];
    const double n = std::sqrt(x * x + y * y + z * z + w * w);
    x /= n, y /= n, z /= n, w /= n;
    Rigid f{{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
             2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
             2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)},
            {q[0], q[stride], q[2 * stride]}};
    return f;
}

constexpr double AABB_INFLATION = 1e-9;  // m: rounding may only ever add a pair, never drop one

// x · Rot(axis, q) for a principal axis (0, 1, 2 = x, y, z): two of x's columns turn.
Rigid turn_about(const Rigid &x, int axis, double q) {
    const double c = std::cos(q), s = std::sin(q);
    const int i = axis == 0 ? 1 : (axis == 1 ? 2 : 0), k = axis == 0 ? 2 : (axis == 1 ? 0 : 1);  // (i, k, axis) is cyclic
    Rigid y = x;
    for (int r = 0; r < 3; ++r) {
        const double a = x.R[3 * r + i], b = x.R[3 * r + k];
        y.R[3 * r + i] = c * a + s * b, y.R[3 * r + k] = -s * a + c * b;
    }
    return y;
}

bool is_identity(const Rigid &x) {
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    return std::equal(x.R, x.R + 9, I) && x.p[0] == 0.0 && x.p[1] == 0.0 && x.p[2] == 0.0;
}

// Which of a collision model's pairs can collide in a batch of states, decided before Coal's
// narrow phase sees them: the pairs whose world AABBs (the AABB of each object's rotated local
// AABB, the box a broad phase tests) overlap in at least one state.  Built once per geometry
// (tetherplan/scene/collision.py); ``overlapping`` is called per batch.
class PairBounds {
  public:
    PairBounds(In<int64_t, nb::shape<-1, 3>> joints, Poses placements, Dirs axes, In<int64_t, nb::ndim<1>> object_joint,
               Poses object_placements, Fixed<-1, 2, 3> boxes, In<int64_t, nb::shape<-1, 2>> pairs)
        : nj_(joints.shape(0)), no_(object_joint.shape(0)), rows_(0) {
        if (placements.shape(0) != nj_ || axes.shape(0) != nj_) throw nb::value_error("PairBounds: one placement and axis per joint");
        if (object_placements.shape(0) != no_ || boxes.shape(0) != no_) throw nb::value_error("PairBounds: one placement and box per object");
        const int64_t *J = joints.data();
        for (size_t j = 0; j < nj_; ++j) {
            const int64_t kind = J[3 * j], parent = J[3 * j + 1], row = J[3 * j + 2];
            if (kind < 0 || kind > 1 || parent >= static_cast<int64_t>(j) || parent < -1 || row < 0)
                throw nb::value_error("PairBounds: joints must be (revolute 0 | free flyer 1, earlier parent or -1, row of q >= 0)");
            kind_.push_back(static_cast<int>(kind)), parent_.push_back(parent), row_.push_back(static_cast<size_t>(row));
            rows_ = std::max(rows_, static_cast<size_t>(row) + (kind == 1 ? 7 : 1));
            joint_placement_.push_back(from_matrix(placements.data() + 16 * j));
            const double *u = axes.data() + 3 * j;
            axis_.insert(axis_.end(), u, u + 3);
            int principal = -1;
            for (int r = 0; r < 3; ++r)
                if (u[r] == 1.0 && u[(r + 1) % 3] == 0.0 && u[(r + 2) % 3] == 0.0) principal = r;
            principal_.push_back(principal);
            placed_identity_.push_back(is_identity(joint_placement_.back()));
        }
        for (size_t o = 0; o < no_; ++o) {
            const int64_t jo = object_joint.data()[o];
            if (jo < -1 || jo >= static_cast<int64_t>(nj_)) throw nb::value_error("PairBounds: object joint out of range");
            object_joint_.push_back(jo);
            object_placement_.push_back(from_matrix(object_placements.data() + 16 * o));
            object_identity_.push_back(is_identity(object_placement_.back()));
            const double *box = boxes.data() + 6 * o;
            for (int r = 0; r < 3; ++r) centre_.push_back(0.5 * (box[r] + box[3 + r])), half_.push_back(0.5 * (box[3 + r] - box[r]));
        }
        for (size_t k = 0; k < 2 * pairs.shape(0); ++k) {
            const int64_t g = pairs.data()[k];
            if (g < 0 || static_cast<size_t>(g) >= no_) throw nb::value_error("PairBounds: pair out of range");
            pairs_.push_back(static_cast<size_t>(g));
        }
    }

    size_t rows() const { return rows_; }

    // (objects, objects) booleans, [a, b] for each listed pair (a, b): may they collide in a state?
    // ... over columns [first, first + count) of the packed states (all from ``first`` by default).
    Out<bool> overlapping(Mat columns, size_t first, std::optional<size_t> count) const {
        if (columns.shape(0) < rows_) throw nb::value_error("PairBounds.overlapping: columns have fewer rows than the model's q");
        const size_t total = columns.shape(1);
        if (first > total || (count && *count > total - first)) throw nb::value_error("PairBounds.overlapping: columns out of range");
        return overlapping_raw(columns.data() + first, total, count ? *count : total - first);
    }

    // The same for n columns starting at ``cols``, consecutive rows ``stride`` apart (rows() or more
    // rows), which the caller vouches for.
    Out<bool> overlapping_raw(const double *cols, size_t stride, size_t n) const {
        const std::vector<char> still = still_joints(cols, stride, n);
        std::vector<double> lo(3 * no_ * n), hi(3 * no_ * n);  // per state, per object
        std::vector<double> ulo(3 * no_, INF), uhi(3 * no_, -INF);  // their union over the states
        std::vector<char> fixed(no_);
        std::vector<Rigid> world(nj_);
        for (size_t c = 0; c < n; ++c) {
            place_joints(cols + c, stride, still, c > 0, world);
            for (size_t o = 0; o < no_; ++o) {
                const int64_t jo = object_joint_[o];
                fixed[o] = jo < 0 || still[static_cast<size_t>(jo)];
                if (c > 0 && fixed[o]) continue;
                double *l = &lo[3 * (no_ * c + o)], *h = &hi[3 * (no_ * c + o)];
                if (jo >= 0 && object_identity_[o])
                    box_of(world[static_cast<size_t>(jo)], o, l, h);
                else
                    box_of(jo < 0 ? object_placement_[o] : compose(world[static_cast<size_t>(jo)], object_placement_[o]), o, l, h);
                for (int r = 0; r < 3; ++r) ulo[3 * o + r] = std::min(ulo[3 * o + r], l[r]), uhi[3 * o + r] = std::max(uhi[3 * o + r], h[r]);
            }
        }
        auto out = make<bool>({no_, no_});
        std::fill(out.data(), out.data() + no_ * no_, false);
        for (size_t k = 0; k + 1 < pairs_.size(); k += 2) {
            const size_t a = pairs_[k], b = pairs_[k + 1];
            if (n == 0 || apart(&ulo[3 * a], &uhi[3 * a], &ulo[3 * b], &uhi[3 * b])) continue;  // most pairs end here
            bool overlap = false;
            for (size_t c = 0; c < n && !overlap; ++c) {
                const size_t ca = fixed[a] ? 0 : c, cb = fixed[b] ? 0 : c;
                overlap = !apart(&lo[3 * (no_ * ca + a)], &hi[3 * (no_ * ca + a)], &lo[3 * (no_ * cb + b)], &hi[3 * (no_ * cb + b)]);
                if (fixed[a] && fixed[b]) break;
            }
            out.data()[a * no_ + b] = overlap;
        }
        return out;
    }

  private:
    size_t nj_, no_, rows_;
    std::vector<int> kind_;
    std::vector<int64_t> parent_, object_joint_;
    std::vector<size_t> row_, pairs_;
    std::vector<Rigid> joint_placement_, object_placement_;
    std::vector<double> axis_, centre_, half_;
    std::vector<int> principal_;  // 0, 1, 2: the revolute axis is x, y or z; -1 otherwise
    std::vector<char> placed_identity_, object_identity_;

    // Joints whose world pose is the same in every state: every joint from the world to it has the
    // same q in all columns (the arm that does not move, a tool at rest).
    std::vector<char> still_joints(const double *cols, size_t stride, size_t n) const {
        std::vector<char> still(nj_, 1);
        for (size_t j = 0; j < nj_; ++j) {
            bool same = parent_[j] < 0 || still[static_cast<size_t>(parent_[j])];
            for (size_t d = 0; d < (kind_[j] == 1 ? 7u : 1u) && same; ++d) {
                const double *q = cols + (row_[j] + d) * stride;
                for (size_t c = 1; c < n && same; ++c) same = q[c] == q[0];
            }
            still[j] = same;
        }
        return still;
    }

    void place_joints(const double *col, size_t stride, const std::vector<char> &still, bool skip_still, std::vector<Rigid> &world) const {
        for (size_t j = 0; j < nj_; ++j) {
            if (skip_still && still[j]) continue;
            const double *q = col + row_[j] * stride;
            const Rigid placed = parent_[j] < 0 ? joint_placement_[j] : compose(world[static_cast<size_t>(parent_[j])], joint_placement_[j]);
            if (kind_[j] == 1)
                world[j] = parent_[j] < 0 && placed_identity_[j] ? free_flyer(q, stride) : compose(placed, free_flyer(q, stride));
            else
                world[j] = principal_[j] >= 0 ? turn_about(placed, principal_[j], q[0]) : compose(placed, revolute(&axis_[3 * j], q[0]));
        }
    }

    // The AABB of object o's box placed at T: centre ± |R|·h.
    void box_of(const Rigid &T, size_t o, double *lo, double *hi) const {
        const double *centre = &centre_[3 * o], *half = &half_[3 * o];
        for (int r = 0; r < 3; ++r) {
            const double *R = T.R + 3 * r;
            const double m = R[0] * centre[0] + R[1] * centre[1] + R[2] * centre[2] + T.p[r];
            const double e = std::fabs(R[0]) * half[0] + std::fabs(R[1]) * half[1] + std::fabs(R[2]) * half[2];
            lo[r] = m - e - AABB_INFLATION, hi[r] = m + e + AABB_INFLATION;
        }
    }

    static bool apart(const double *lo_a, const double *hi_a, const double *lo_b, const double *hi_b) {
        return lo_a[0] > hi_b[0] || lo_b[0] > hi_a[0] || lo_a[1] > hi_b[1] || lo_b[1] > hi_a[1] || lo_a[2] > hi_b[2] || lo_b[2] > hi_a[2];
    }
};

// --- one arm's kinematics -----------------------------------------------------------------

// A serial chain read from a URDF (tetherplan/scene/robot.py builds it from Pinocchio's model):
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

// --- the Python surface -----------------------------------------------------------------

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

Out<int64_t> bisection_order(size_t n) {
    auto out = make<int64_t>({n});
    const auto order = bisection(n);
    std::copy(order.begin(), order.end(), out.data());
    return out;
}

nb::tuple pack(Mat Q, Poses poses, In<int64_t, nb::ndim<1>> order, Fixed<3> anchor, double exempt, double piece, size_t pieces,
               double min_len, double max_len, double sag, double stiff, double cos_exit, bool has_tool) {
    const size_t n = order.shape(0), m = poses.shape(0);
    if (m != 1 && m != Q.shape(0)) throw nb::value_error("pack: poses must be one, or one per state");
    for (size_t c = 0; c < n; ++c)
        if (order.data()[c] < 0 || static_cast<size_t>(order.data()[c]) >= Q.shape(0)) throw nb::value_error("pack: order out of range");
    const CableLayout cl{exempt, piece, min_len, max_len, sag, stiff, cos_exit, pieces, Q.shape(1)};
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

// The tool held by one arm: what stays fixed while its edges and states are checked (the other
// arm's joints, the moving arm's chain ending at the tool, anchor, region, thresholds, cable
// layout, and the bounds of the query's collision pairs), so that a check passes only the states.
class HeldTool {
  public:
    HeldTool(Vec q_full, size_t offset, const Chain &chain, Fixed<3> anchor, Fixed<4> region, Fixed<12> params, size_t pieces,
             const PairBounds *bounds)
        : config_(q_full, offset, chain.dof(), "HeldTool"), chain_(chain), layout_(layout(params.data(), pieces, q_full.shape(0))), bounds_(bounds) {
        if (bounds && bounds->rows() > layout_.rows()) throw nb::value_error("HeldTool: the bounds need more rows than a packed state has");
        std::copy(anchor.data(), anchor.data() + 3, anchor_);
        std::copy(region.data(), region.data() + 4, region_);
        std::copy(params.data(), params.data() + 12, params_);
    }

    Out<double> params() const {
        auto out = make<double>({8});
        std::copy(params_, params_ + 8, out.data());
        return out;
    }

    // The edge q1 -> q2: dense states (joint steps <= params[0], refined up to five times until
    // consecutive cable directions turn <= params[1]), tool poses, θ, the accumulators from
    // ``start`` = (A_Θ, A_φ, twist), the cable verdict (θ <= params[2], Γ <= params[3], |twist| <= params[11];
    // infinite when off), and — when
    // the cable passes and ``with_columns`` — the states after q1 packed in bisection order and
    // whether their cable lengths are in range.
    nb::tuple motion(Vec q1, Vec q2, Fixed<3> start, bool with_columns) const {
        config_.check(q1, "HeldTool.motion"), config_.check(q2, "HeldTool.motion");
        const size_t d = config_.dof();
        const double *p = params_, *a1 = q1.data(), *a2 = q2.data();
        double span = 0.0;
        for (size_t i = 0; i < d; ++i) span = std::max(span, std::fabs(a2[i] - a1[i]));
        size_t n = std::max<size_t>(1, static_cast<size_t>(std::ceil(span / p[0])));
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
            if (turn <= p[1]) break;
            n = static_cast<size_t>(std::ceil(static_cast<double>(n) * turn / p[1] * 1.1));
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
            cable_ok = !(theta[k] > p[2] || std::fabs(a_theta.data()[k]) + std::fabs(a_phi.data()[k]) > p[3] ||
                         std::fabs(twist.data()[k]) > p[11]);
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

    // One state: its packed column, whether its cable passes (length in range, θ <= params[2]), and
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
        return nb::make_tuple(out, hangs && !(theta > params_[2]), active);
    }

  private:
    Configuration config_;
    Chain chain_;
    CableLayout layout_;
    const PairBounds *bounds_;
    double anchor_[3], region_[4], params_[12];
};

// An arm moving without the tool (which rests, or is held by the other arm, at a pose that does
// not change during the motion): an edge densified and packed in one call, as ``HeldTool``.
class Transit {
  public:
    Transit(Vec q_full, size_t offset, size_t dof, Transform4 world_T_tool, Fixed<3> anchor, Fixed<12> params, size_t pieces, bool has_tool)
        : config_(q_full, offset, dof, "Transit"), layout_(layout(params.data(), pieces, q_full.shape(0))), step_(params.data()[0]),
          has_tool_(has_tool) {
        if (!(step_ > 0.0)) throw nb::value_error("Transit: the joint step must be positive");
        std::copy(world_T_tool.data(), world_T_tool.data() + 16, tool_);
        std::copy(anchor.data(), anchor.data() + 3, anchor_);
    }

    // The edge q1 -> q2 at joint steps <= params[0]: its states (n+1, dof), the states after q1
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

NB_MODULE(_kernels, m) {
    m.doc() = "Compiled hot paths of tetherplan (see tetherplan.kernels).";
    nb::class_<PairBounds>(m, "PairBounds")
        .def(nb::init<In<int64_t, nb::shape<-1, 3>>, Poses, Dirs, In<int64_t, nb::ndim<1>>, Poses, Fixed<-1, 2, 3>, In<int64_t, nb::shape<-1, 2>>>(),
             "joints"_a, "placements"_a, "axes"_a, "object_joint"_a, "object_placements"_a, "boxes"_a, "pairs"_a)
        .def("overlapping", &PairBounds::overlapping, "columns"_a, "first"_a = 0, "count"_a = nb::none())
        .def_prop_ro("rows", &PairBounds::rows);
    nb::class_<Chain>(m, "Chain")
        .def(nb::init<Poses, Dirs, In<int64_t, nb::ndim<1>>, Transform4, Transform4>(), "placements"_a, "axes"_a, "kinds"_a,
             "world_T_root"_a, "last_T_x"_a)
        .def("fk", &Chain::fk, "q"_a)
        .def("with_tip", &Chain::with_tip, "last_T_x"_a)
        .def("ik", &Chain::ik, "targets"_a, "seeds"_a, "lower"_a, "upper"_a, "iterations"_a = 200, "tolerance"_a = 1e-10, "damping"_a = 1e-2,
             "max_step"_a = 0.5, "threads"_a = 1)
        .def_prop_ro("dof", &Chain::dof)
        .def_prop_ro("revolute", &Chain::revolute_joints, nb::rv_policy::move);
    m.def("cable", &cable, "world_T_tool"_a, "anchor"_a);
    m.def("hang", &hang, "world_T_tool"_a, "anchor"_a, "exempt"_a, "sag"_a, "stiff"_a);
    m.def("max_step", &max_step, "b"_a);
    m.def("accumulate", &accumulate, "b"_a, "region"_a, "start_theta"_a, "start_phi"_a);
    m.def("spin", &spin, "world_T_tool"_a, "start"_a = 0.0);
    m.def("quat_xyzw", &quat_xyzw, "R"_a);
    m.def("bisection_order", &bisection_order, "n"_a);
    m.def("ik_select", &ik_select, "raw"_a, "seeds"_a, "lower"_a, "upper"_a, "periodic"_a = nb::none(), "same"_a = 1e-9);
    m.def("pack", &pack, "Q"_a, "poses"_a, "order"_a, "anchor"_a, "exempt"_a, "piece"_a, "pieces"_a, "min_len"_a, "max_len"_a, "sag"_a, "stiff"_a, "cos_exit"_a, "has_tool"_a);
    nb::class_<HeldTool>(m, "HeldTool")
        .def(nb::init<Vec, size_t, const Chain &, Fixed<3>, Fixed<4>, Fixed<12>, size_t, const PairBounds *>(), "q_full"_a, "offset"_a,
             "chain"_a, "anchor"_a, "region"_a, "params"_a, "pieces"_a, "bounds"_a = nb::none(), nb::keep_alive<1, 9>())
        .def("motion", &HeldTool::motion, "q1"_a, "q2"_a, "start"_a, "with_columns"_a = true)
        .def("state", &HeldTool::state, "q"_a)
        .def_prop_ro("params", &HeldTool::params, nb::rv_policy::move);
    nb::class_<Transit>(m, "Transit")
        .def(nb::init<Vec, size_t, size_t, Transform4, Fixed<3>, Fixed<12>, size_t, bool>(), "q_full"_a, "offset"_a, "dof"_a,
             "world_T_tool"_a, "anchor"_a, "params"_a, "pieces"_a, "has_tool"_a)
        .def("motion", &Transit::motion, "q1"_a, "q2"_a);
    m.def("topp", &topp, "grid"_a, "d1"_a, "d2"_a, "v"_a, "a"_a);
    m.def("time_piece", &time_piece, "corners"_a, "deviations"_a, "v"_a, "a"_a, "period"_a, "grid"_a, "margin"_a);
}
