// Coal's narrow phase, called from the compiled kernels on the very objects Pinocchio's geometry model holds.
//
// Part of the compiled kernels (_kernels.cpp).  The pair bounds (bounds.hpp) place every object in every state; this
// part asks Coal, pair by pair and state by state, whether two placed objects collide, exactly as Pinocchio's
// computeCollision asks it (the same geometries, the same requests and their security margins, the same
// distance_upper_bound), without Pinocchio placing the whole model again in every state.

#pragma once

#include <boost/python/extract.hpp>
#include <boost/python/handle.hpp>
#include <boost/python/object.hpp>
#include <coal/collision.h>
#include <coal/collision_data.h>

#include "common.hpp"

namespace {  // internal linkage: the compiler may inline and drop what one translation unit uses

// A pair list's narrow phase: per pair, Coal's collision functor on its two geometries and the pair's request.
// The geometries and requests are read from Pinocchio's Python objects (Boost.Python), whose C++ objects they
// are: no shape is rebuilt, so Coal sees the same hulls, primitives and margins whichever calls it.
class NarrowPhase {
  public:
    NarrowPhase(nb::list geometries, nb::list requests, In<int64_t, nb::shape<-1, 2>> pairs) {
        namespace bp = boost::python;
        const size_t np = pairs.shape(0);
        if (nb::len(requests) != np) throw nb::value_error("NarrowPhase: one request per pair");
        std::vector<const coal::CollisionGeometry *> shapes;
        for (nb::handle g : geometries) {
            bp::object o{bp::handle<>(bp::borrowed(g.ptr()))};
            bp::extract<coal::CollisionGeometry *> shape(o);
            if (!shape.check() || shape() == nullptr) throw nb::type_error("NarrowPhase: geometries must be Coal collision geometries");
            shapes.push_back(shape());
            owners_.push_back(nb::borrow(g));  // the Python object keeps the geometry alive
        }
        for (size_t k = 0; k < np; ++k) {
            const int64_t a = pairs.data()[2 * k], b = pairs.data()[2 * k + 1];
            if (a < 0 || b < 0 || static_cast<size_t>(a) >= shapes.size() || static_cast<size_t>(b) >= shapes.size())
                throw nb::value_error("NarrowPhase: pair out of range");
            bp::object o{bp::handle<>(bp::borrowed(requests[k].ptr()))};
            bp::extract<const coal::CollisionRequest &> request(o);
            if (!request.check()) throw nb::type_error("NarrowPhase: requests must be Coal collision requests");
            // The pair bounds grow each box by 10 µm only: a pair with a positive margin could be culled in collision.
            if (request().security_margin > 0.0) throw nb::value_error("NarrowPhase: a pair's security margin must not be positive");
            requests_.push_back(request());
            // As Pinocchio's computeCollision sets it before every call.
            requests_.back().distance_upper_bound = requests_.back().security_margin + 1e-6;
            functors_.emplace_back(new coal::ComputeCollision(shapes[static_cast<size_t>(a)], shapes[static_cast<size_t>(b)]));
            pairs_.push_back(static_cast<size_t>(a)), pairs_.push_back(static_cast<size_t>(b));
        }
    }

    NarrowPhase(const NarrowPhase &) = delete;
    NarrowPhase &operator=(const NarrowPhase &) = delete;

    const std::vector<size_t> &pairs() const { return pairs_; }

    // Whether pair k's objects collide, placed at world_T_a and world_T_b (R row-major, p).
    bool collides(size_t k, const double *Ra, const double *pa, const double *Rb, const double *pb) const {
        result_.clear();
        const coal::Transform3s ta(to_matrix(Ra), coal::Vec3s(pa[0], pa[1], pa[2])), tb(to_matrix(Rb), coal::Vec3s(pb[0], pb[1], pb[2]));
        (*functors_[k])(ta, tb, requests_[k], result_);
        return result_.isCollision();
    }

  private:
    std::vector<nb::object> owners_;
    std::vector<coal::CollisionRequest> requests_;
    std::vector<std::unique_ptr<coal::ComputeCollision>> functors_;
    std::vector<size_t> pairs_;
    mutable coal::CollisionResult result_;

    static coal::Matrix3s to_matrix(const double *R) {
        coal::Matrix3s M;
        M << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
        return M;
    }
};

}  // namespace
