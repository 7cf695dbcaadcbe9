// Bounding the collision model over a batch of states: the broad phase before Coal's narrow phase.
//
// Part of the compiled kernels: _kernels.cpp includes every part into one translation unit, so the compiler
// sees each hot path whole (no call crosses a file boundary at run time).  Documented in tetherplan/kernels.py.

#pragma once

#include "common.hpp"
#include "narrow.hpp"

namespace {  // internal linkage: the compiler may inline and drop what one translation unit uses

// --- bounding the collision model over a batch of states ---------------------------------

struct Rigid {
    double R[9], p[3];  // world_T_x, R row-major
};

// c = a · b (c must be neither a nor b).
void compose_into(const Rigid &a, const Rigid &b, Rigid &c) {
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) c.R[3 * r + k] = a.R[3 * r] * b.R[k] + a.R[3 * r + 1] * b.R[3 + k] + a.R[3 * r + 2] * b.R[6 + k];
        c.p[r] = a.R[3 * r] * b.p[0] + a.R[3 * r + 1] * b.p[1] + a.R[3 * r + 2] * b.p[2] + a.p[r];
    }
}

Rigid compose(const Rigid &a, const Rigid &b) {
    Rigid c;
    compose_into(a, b, c);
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

// m: every box is grown by this much, so that a pair is dropped only when its objects are further apart than Coal's
// GJK tolerance (1e-6 m: two shapes closer than that are in collision for Coal) and rounding may only add a pair.
constexpr double BOUNDS_MARGIN = 1e-5;
constexpr size_t FIRST_BATCH = 2, GROWTH = 4;  // the batches a motion's states are checked in: 2, 8, 32, ... states

// y = x · Rot(axis, q) for a principal axis (0, 1, 2 = x, y, z): two of x's columns turn (y must not be x).
void turn_about_into(const Rigid &x, int axis, double q, Rigid &y) {
    const double c = std::cos(q), s = std::sin(q);
    const int i = axis == 0 ? 1 : (axis == 1 ? 2 : 0), k = axis == 0 ? 2 : (axis == 1 ? 0 : 1);  // (i, k, axis) is cyclic
    y = x;
    for (int r = 0; r < 3; ++r) {
        const double a = x.R[3 * r + i], b = x.R[3 * r + k];
        y.R[3 * r + i] = c * a + s * b, y.R[3 * r + k] = -s * a + c * b;
    }
}

Rigid turn_about(const Rigid &x, int axis, double q) {
    Rigid y;
    turn_about_into(x, axis, q, y);
    return y;
}

bool is_identity(const Rigid &x) {
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    return std::equal(x.R, x.R + 9, I) && x.p[0] == 0.0 && x.p[1] == 0.0 && x.p[2] == 0.0;
}

// Which of a collision model's pairs can collide in a batch of states, decided before Coal's
// narrow phase sees them: the pairs whose boxes overlap in at least one state.  Each object's box is
// its local AABB placed in the world (an oriented box that holds the object); two of them are tested
// as a broad phase does first (their world AABBs) and, where those overlap, by the separating-axis
// test of the two oriented boxes, which is exact for boxes: a pair is dropped only where its boxes,
// and so its objects, are apart.  Built once per geometry (tetherplan/cell/collision.py);
// ``overlapping`` is called per batch.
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
        const size_t n = count ? *count : total - first;
        const Placed s = place(columns.data() + first, total, n);
        auto out = make<bool>({no_, no_});
        std::fill(out.data(), out.data() + no_ * no_, false);
        for (size_t k = 0; k + 1 < pairs_.size(); k += 2) {
            const size_t a = pairs_[k], b = pairs_[k + 1];
            if (n == 0 || s.union_apart(a, b)) continue;  // most pairs end here
            bool overlap = false;
            for (size_t c = 0; c < n && !overlap; ++c) {
                overlap = !s.apart(c, a, b, half_);
                if (s.fixed[a] && s.fixed[b]) break;
            }
            out.data()[a * no_ + b] = overlap;
        }
        return out;
    }

    // Per packed state of columns [first, first + count), whether it collides: Coal's narrow phase (``narrow``, built
    // on the same pair list) on the pairs whose boxes overlap in that state, placed where the bounds place them.  With
    // ``stop``, the first collision ends the batch (later states reported free), as Pinocchio's batched call does.
    Out<bool> collide(Mat columns, const NarrowPhase &narrow, bool stop, size_t first, std::optional<size_t> count) const {
        if (columns.shape(0) < rows_) throw nb::value_error("PairBounds.collide: columns have fewer rows than the model's q");
        const size_t total = columns.shape(1);
        if (first > total || (count && *count > total - first)) throw nb::value_error("PairBounds.collide: columns out of range");
        check_narrow(narrow, "PairBounds.collide");
        const size_t n = count ? *count : total - first;
        auto out = make<bool>({n});
        collide_raw(columns.data() + first, total, n, narrow, stop, out.data());
        return out;
    }

    // Whether every packed state of columns is free (``free`` below), for Python.
    bool all_free(Mat columns, const NarrowPhase &narrow) const {
        if (columns.shape(0) < rows_) throw nb::value_error("PairBounds.all_free: columns have fewer rows than the model's q");
        check_narrow(narrow, "PairBounds.all_free");
        return free(columns.data(), columns.shape(1), columns.shape(1), narrow);
    }

    // Whether every one of n packed states (``cols``, rows ``stride`` apart, which the caller vouches for) is free.  The
    // states go in batches of growing size (GROWTH times the last): in bisection order the first are a motion's end
    // and midpoint, then its quarter points, where most colliding motions collide (about half the planner's checked
    // edges stop at the first two), so the later states need not even be placed.
    bool free(const double *cols, size_t stride, size_t n, const NarrowPhase &narrow) const {
        const std::unique_ptr<bool[]> hit(new bool[std::max<size_t>(n, 1)]);
        for (size_t first = 0, size = FIRST_BATCH; first < n; first += size, size *= GROWTH) {
            const size_t count = std::min(size, n - first);
            if (collide_raw(cols + first, stride, count, narrow, true, hit.get())) return false;
        }
        return true;
    }

    void check_narrow(const NarrowPhase &narrow, const char *who) const {
        if (narrow.pairs() != pairs_) throw nb::value_error((std::string(who) + ": the narrow phase checks another pair list than the bounds").c_str());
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

    // A batch's objects placed: per state and object, its pose, its box's world centre (the box turns with the pose)
    // and AABB; the AABBs' union over the states, and which objects stand still (their first state's entries stand for
    // every state's).
    struct Placed {
        size_t no;
        std::unique_ptr<double[]> lo, hi, centre;
        std::unique_ptr<Rigid[]> pose;
        std::vector<double> ulo, uhi;
        std::vector<char> fixed;

        // Where object o's entries for state c are.
        size_t at(size_t c, size_t o) const { return no * (fixed[o] ? 0 : c) + o; }

        bool union_apart(size_t a, size_t b) const { return PairBounds::apart(&ulo[3 * a], &uhi[3 * a], &ulo[3 * b], &uhi[3 * b]); }

        // Whether objects a and b are apart in state c: their AABBs, then their oriented boxes (half extents ``half``).
        bool apart(size_t c, size_t a, size_t b, const std::vector<double> &half) const {
            const size_t ia = at(c, a), ib = at(c, b);
            return PairBounds::apart(&lo[3 * ia], &hi[3 * ia], &lo[3 * ib], &hi[3 * ib]) ||
                   PairBounds::boxes_apart(pose[ia].R, &centre[3 * ia], &half[3 * a], pose[ib].R, &centre[3 * ib], &half[3 * b]);
        }
    };

    Placed place(const double *cols, size_t stride, size_t n) const {
        const std::vector<char> still = still_joints(cols, stride, n);
        // Per state, per object (left uninitialized: a still object's are written and read for the first state only).
        Placed s{no_,
                 std::unique_ptr<double[]>(new double[3 * no_ * n]),
                 std::unique_ptr<double[]>(new double[3 * no_ * n]),
                 std::unique_ptr<double[]>(new double[3 * no_ * n]),
                 std::unique_ptr<Rigid[]>(new Rigid[no_ * n]),
                 std::vector<double>(3 * no_, INF),
                 std::vector<double>(3 * no_, -INF),
                 std::vector<char>(no_)};
        std::vector<Rigid> world(nj_);
        for (size_t c = 0; c < n; ++c) {
            place_joints(cols + c, stride, still, c > 0, world);
            for (size_t o = 0; o < no_; ++o) {
                const int64_t jo = object_joint_[o];
                s.fixed[o] = jo < 0 || still[static_cast<size_t>(jo)];
                if (c > 0 && s.fixed[o]) continue;
                const size_t i = no_ * c + o;
                double *l = &s.lo[3 * i], *h = &s.hi[3 * i];
                if (jo < 0 || object_identity_[o])
                    s.pose[i] = jo < 0 ? object_placement_[o] : world[static_cast<size_t>(jo)];
                else
                    compose_into(world[static_cast<size_t>(jo)], object_placement_[o], s.pose[i]);
                box_of(s.pose[i], o, l, h, &s.centre[3 * i]);
                for (int r = 0; r < 3; ++r) s.ulo[3 * o + r] = std::min(s.ulo[3 * o + r], l[r]), s.uhi[3 * o + r] = std::max(s.uhi[3 * o + r], h[r]);
            }
        }
        return s;
    }

    // ``collide``'s verdicts into out[0..n); whether any state collides.
    bool collide_raw(const double *cols, size_t stride, size_t n, const NarrowPhase &narrow, bool stop, bool *out) const {
        std::fill(out, out + n, false);
        const Placed s = place(cols, stride, n);
        std::vector<size_t> maybe;  // the pairs whose boxes' unions over the batch overlap
        for (size_t k = 0; k + 1 < pairs_.size(); k += 2)
            if (n > 0 && !s.union_apart(pairs_[k], pairs_[k + 1])) maybe.push_back(k);
        std::vector<signed char> still(maybe.size(), -1);  // the verdict of a pair of two still objects, once known
        bool any = false;
        for (size_t c = 0; c < n; ++c) {
            bool hit = false;
            for (size_t i = 0; i < maybe.size() && !hit; ++i) {
                const size_t a = pairs_[maybe[i]], b = pairs_[maybe[i] + 1];
                const bool both_still = s.fixed[a] && s.fixed[b];
                if (both_still && still[i] >= 0) {
                    hit = still[i] == 1;
                    continue;
                }
                const Rigid &A = s.pose[s.at(c, a)], &B = s.pose[s.at(c, b)];
                hit = !s.apart(c, a, b, half_) && narrow.collides(maybe[i] / 2, A.R, A.p, B.R, B.p);
                if (both_still) still[i] = hit;
            }
            out[c] = hit, any = any || hit;
            if (hit && stop) break;
        }
        return any;
    }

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
            Rigid composed;  // the joint's frame before its motion, when it has a parent
            if (parent_[j] >= 0) compose_into(world[static_cast<size_t>(parent_[j])], joint_placement_[j], composed);
            const Rigid &placed = parent_[j] < 0 ? joint_placement_[j] : composed;
            if (kind_[j] == 1) {
                if (parent_[j] < 0 && placed_identity_[j])
                    world[j] = free_flyer(q, stride);
                else
                    compose_into(placed, free_flyer(q, stride), world[j]);
            } else if (principal_[j] >= 0) {
                turn_about_into(placed, principal_[j], q[0], world[j]);
            } else {
                compose_into(placed, revolute(&axis_[3 * j], q[0]), world[j]);
            }
        }
    }

    // Object o's box placed at T: its world centre and its AABB, centre ± |R|·h.
    void box_of(const Rigid &T, size_t o, double *lo, double *hi, double *world_centre) const {
        const double *centre = &centre_[3 * o], *half = &half_[3 * o];
        for (int r = 0; r < 3; ++r) {
            const double *R = T.R + 3 * r;
            const double m = R[0] * centre[0] + R[1] * centre[1] + R[2] * centre[2] + T.p[r];
            const double e = std::fabs(R[0]) * half[0] + std::fabs(R[1]) * half[1] + std::fabs(R[2]) * half[2];
            world_centre[r] = m;
            lo[r] = m - e - BOUNDS_MARGIN, hi[r] = m + e + BOUNDS_MARGIN;
        }
    }

    // Whether two oriented boxes (rotation R, centre p; half extents ha, hb) are apart: the separating-axis test
    // over their 15 candidate axes (Gottschalk's), each box grown by BOUNDS_MARGIN and every |R_ij| by
    // SAT_SLACK, so that near-parallel edges (whose cross product vanishes) only ever keep a pair.
    static bool boxes_apart(const double *RA, const double *pa, const double *ha, const double *RB, const double *pb, const double *hb) {
        constexpr double SAT_SLACK = 1e-9;
        double R[3][3], AR[3][3], t[3], d[3], a[3], b[3];
        for (int i = 0; i < 3; ++i) d[i] = pb[i] - pa[i], a[i] = ha[i] + BOUNDS_MARGIN, b[i] = hb[i] + BOUNDS_MARGIN;
        for (int i = 0; i < 3; ++i) {
            t[i] = RA[i] * d[0] + RA[3 + i] * d[1] + RA[6 + i] * d[2];  // d in A's frame
            for (int j = 0; j < 3; ++j) {
                R[i][j] = RA[i] * RB[j] + RA[3 + i] * RB[3 + j] + RA[6 + i] * RB[6 + j];  // B's axis j in A's frame
                AR[i][j] = std::fabs(R[i][j]) + SAT_SLACK;
            }
        }
        for (int i = 0; i < 3; ++i)
            if (std::fabs(t[i]) > a[i] + b[0] * AR[i][0] + b[1] * AR[i][1] + b[2] * AR[i][2]) return true;
        for (int j = 0; j < 3; ++j)
            if (std::fabs(t[0] * R[0][j] + t[1] * R[1][j] + t[2] * R[2][j]) > a[0] * AR[0][j] + a[1] * AR[1][j] + a[2] * AR[2][j] + b[j]) return true;
        for (int i = 0; i < 3; ++i) {
            const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
            for (int j = 0; j < 3; ++j) {
                const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
                const double ra = a[i1] * AR[i2][j] + a[i2] * AR[i1][j], rb = b[j1] * AR[i][j2] + b[j2] * AR[i][j1];
                if (std::fabs(t[i2] * R[i1][j] - t[i1] * R[i2][j]) > ra + rb) return true;
            }
        }
        return false;
    }

    static bool apart(const double *lo_a, const double *hi_a, const double *lo_b, const double *hi_b) {
        return lo_a[0] > hi_b[0] || lo_b[0] > hi_a[0] || lo_a[1] > hi_b[1] || lo_b[1] > hi_a[1] || lo_a[2] > hi_b[2] || lo_b[2] > hi_a[2];
    }
};

}  // namespace
