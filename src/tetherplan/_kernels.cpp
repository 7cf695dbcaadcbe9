// The compiled hot paths of state and motion validation and of time parameterization.
//
// One implementation of each definition, used by the planner, `tetherplan check` and the tests
// (tests/reference.py holds the NumPy readings they are tested against); documented in
// tetherplan/kernels.py and docs/method.md.  Angles are degrees at this module's surface,
// lengths metres.  Built by scikit-build-core with nanobind when the package is installed.
//
// The parts, bottom up: common.hpp (array types), cable.hpp, narrow.hpp (Coal), bounds.hpp, chain.hpp, validity.hpp, timing.hpp;
// this file is their Python surface.

#include "kernels_src/common.hpp"
#include "kernels_src/cable.hpp"
#include "kernels_src/narrow.hpp"
#include "kernels_src/bounds.hpp"
#include "kernels_src/chain.hpp"
#include "kernels_src/validity.hpp"
#include "kernels_src/timing.hpp"



NB_MODULE(_kernels, m) {
    m.doc() = "Compiled hot paths of tetherplan (see tetherplan.kernels).";
    m.attr("_COAL_VERSION") = COAL_VERSION;  // the Coal whose classes the narrow phase uses in place
    nb::class_<PairBounds>(m, "PairBounds")
        .def(nb::init<In<int64_t, nb::shape<-1, 3>>, Poses, Dirs, In<int64_t, nb::ndim<1>>, Poses, Fixed<-1, 2, 3>, In<int64_t, nb::shape<-1, 2>>>(),
             "joints"_a, "placements"_a, "axes"_a, "object_joint"_a, "object_placements"_a, "boxes"_a, "pairs"_a)
        .def("overlapping", &PairBounds::overlapping, "columns"_a, "first"_a = 0, "count"_a = nb::none())
        .def("all_free", &PairBounds::all_free, "columns"_a, "narrow"_a)
        .def("collide", &PairBounds::collide, "columns"_a, "narrow"_a, "stop"_a, "first"_a = 0, "count"_a = nb::none())
        .def_prop_ro("rows", &PairBounds::rows);
    nb::class_<NarrowPhase>(m, "NarrowPhase")
        .def(nb::init<nb::list, nb::list, In<int64_t, nb::shape<-1, 2>>>(), "geometries"_a, "requests"_a, "pairs"_a);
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
    nb::class_<CableLayout>(m, "CableLayout")
        .def("__init__",
             [](CableLayout *self, double exempt, double piece, size_t pieces, double min_len, double max_len, double sag, double stiff,
                double cos_exit) { new (self) CableLayout{exempt, piece, pieces, min_len, max_len, sag, stiff, cos_exit}; },
             "exempt"_a, "piece"_a, "pieces"_a, "min_len"_a, "max_len"_a, "sag"_a, "stiff"_a, "cos_exit"_a)
        .def_ro("exempt", &CableLayout::exempt)
        .def_ro("piece", &CableLayout::piece)
        .def_ro("pieces", &CableLayout::pieces)
        .def_ro("min_len", &CableLayout::min_len)
        .def_ro("max_len", &CableLayout::max_len)
        .def_ro("sag", &CableLayout::sag)
        .def_ro("stiff", &CableLayout::stiff)
        .def_ro("cos_exit", &CableLayout::cos_exit);
    nb::class_<EdgeLimits>(m, "EdgeLimits")
        .def("__init__",
             [](EdgeLimits *self, double joint_step, double max_turn_deg, double bending_max_deg, double accumulation_max_deg,
                double twist_max_deg) { new (self) EdgeLimits{joint_step, max_turn_deg, bending_max_deg, accumulation_max_deg, twist_max_deg}; },
             "joint_step"_a, "max_turn_deg"_a, "bending_max_deg"_a, "accumulation_max_deg"_a, "twist_max_deg"_a)
        .def_ro("joint_step", &EdgeLimits::joint_step)
        .def_ro("max_turn_deg", &EdgeLimits::max_turn_deg)
        .def_ro("bending_max_deg", &EdgeLimits::bending_max_deg)
        .def_ro("accumulation_max_deg", &EdgeLimits::accumulation_max_deg)
        .def_ro("twist_max_deg", &EdgeLimits::twist_max_deg);
    m.def("pack", &pack, "Q"_a, "poses"_a, "order"_a, "anchor"_a, "cable"_a, "has_tool"_a);
    nb::class_<HeldTool>(m, "HeldTool")
        .def(nb::init<Vec, size_t, const Chain &, Fixed<3>, Fixed<4>, const EdgeLimits &, const CableLayout &, const PairBounds *,
                      const NarrowPhase *>(),
             "q_full"_a, "offset"_a, "chain"_a, "anchor"_a, "region"_a, "limits"_a, "cable"_a, "bounds"_a = nb::none(), "narrow"_a = nb::none(),
             nb::keep_alive<1, 9>(), nb::keep_alive<1, 10>())
        .def("motion", &HeldTool::motion, "q1"_a, "q2"_a, "start"_a, "with_columns"_a = true)
        .def("check", &HeldTool::check, "q1"_a, "q2"_a, "start"_a)
        .def("state", &HeldTool::state, "q"_a)
        .def_prop_ro("limits", &HeldTool::limits);
    nb::class_<Transit>(m, "Transit")
        .def(nb::init<Vec, size_t, size_t, Transform4, Fixed<3>, double, const CableLayout &, bool, const PairBounds *, const NarrowPhase *>(),
             "q_full"_a, "offset"_a, "dof"_a, "world_T_tool"_a, "anchor"_a, "joint_step"_a, "cable"_a, "has_tool"_a, "bounds"_a = nb::none(),
             "narrow"_a = nb::none(), nb::keep_alive<1, 10>(), nb::keep_alive<1, 11>())
        .def("motion", &Transit::motion, "q1"_a, "q2"_a)
        .def("check", &Transit::check, "q1"_a, "q2"_a);
    m.def("topp", &topp, "grid"_a, "d1"_a, "d2"_a, "v"_a, "a"_a);
    m.def("time_piece", &time_piece, "corners"_a, "deviations"_a, "v"_a, "a"_a, "period"_a, "grid"_a, "margin"_a);
}
