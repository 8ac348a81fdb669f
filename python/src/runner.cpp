// fieldsense.runner: what couples the core to a work cell — the UR
// kinematics and the emulated UR5's moves, the emulated IR camera, the
// ground-truth table — and the scenario and experiment of `fieldsense run`.
#include <filesystem>
#include <sstream>

#include "app/commands.h"
#include "common.h"
#include "experiment/run_directory.h"
#include "experiment/scenario_part.h"
#include "fieldsense/filter/filter.h"
#include "fieldsense/runner/camera/thermal_camera.h"
#include "fieldsense/runner/experiment/experiment.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/runner/process/ground_truth.h"
#include "fieldsense/runner/robot/robot_driver.h"
#include "fieldsense/runner/robot/ur_kinematics.h"

namespace fieldsense::python {

using namespace runner;

namespace {

// A scenario as `fieldsense run` builds it, and its part.
struct Scenario {
  ScenarioConfig config;
  std::shared_ptr<const ScenarioPart> part;
};

Scenario make_scenario(const py::object& config, const std::vector<std::string>& overrides) {
  Scenario s;
  if (config.is_none()) s.config = load_scenario("", overrides);
  else if (py::isinstance<py::dict>(config)) {
    const py::object json = py::module_::import("json");
    s.config = parse_scenario(py::cast<std::string>(json.attr("dumps")(config)), "the config dict", overrides);
  } else if (py::isinstance<py::str>(config) || py::hasattr(config, "__fspath__")) {
    s.config = load_scenario(py::cast<std::string>(py::module_::import("os").attr("fspath")(config)), overrides);
  } else {
    throw InputError("Scenario: config must be None (the default scenario), a path or a dict, not " +
                     py::cast<std::string>(py::str(config.get_type())));
  }
  s.part = make_scenario_part(s.config);
  return s;
}

// The emulated IR camera of a scenario: renders the truth at the pose it
// is given, through the part's surface and occluders at that time.
struct IrCamera {
  std::shared_ptr<const ScenarioPart> part;
  camera::IrCameraOptions options;
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  std::unique_ptr<camera::EmulatedIrCamera> camera;
};

py::dict move_dict(const robot::MoveResult& r) {
  py::dict d;
  d["ok"] = r.ok;
  d["reason"] = robot::to_string(r.reason);
  d["duration"] = r.duration;
  d["waypoints"] = r.waypoints;
  return d;
}

robot::Joints joints_of(const std::vector<double>& q, const std::string& what) {
  if (q.size() != 6) throw InputError(what + ": " + std::to_string(q.size()) + " joint angles given, expected 6");
  robot::Joints j;
  std::copy(q.begin(), q.end(), j.begin());
  return j;
}

// The files of a run directory (docs/outputs.md) that exist.
py::dict run_files(const std::string& dir) {
  py::dict d;
  d["directory"] = dir;
  for (const char* f : {"config.yaml", "metrics.csv", "views.csv", "parameters.csv", "belief.h5", "belief.pvd", "figure.png",
                        "figure.svg", "report.md", "summary.json", "checkpoint.h5"})
    if (std::filesystem::exists(std::filesystem::path(dir) / f)) d[py::str(f)] = (std::filesystem::path(dir) / f).string();
  return d;
}

}  // namespace

void bind_runner(py::module_& m) {
  // --- kinematics ------------------------------------------------------
  py::class_<robot::UrModel>(m, "UrModel", "Universal Robots DH parameters, m: d1, a2, a3, d4, d5, d6.")
      .def(py::init(&robot::UrModel::by_name), py::arg("name") = "ur5", "ur5, ur5e or ur10.")
      .def_readonly("name", &robot::UrModel::name)
      .def_readonly("d1", &robot::UrModel::d1)
      .def_readonly("a2", &robot::UrModel::a2)
      .def_readonly("a3", &robot::UrModel::a3)
      .def_readonly("d4", &robot::UrModel::d4)
      .def_readonly("d5", &robot::UrModel::d5)
      .def_readonly("d6", &robot::UrModel::d6);
  m.def(
      "forward_kinematics",
      [](const robot::UrModel& model, const std::vector<double>& q) { return from_pose(robot::forward_kinematics(model, joints_of(q, "forward_kinematics"))); },
      py::arg("model"), py::arg("q"), "X_BF: the flange (tool) in the base frame, for joint angles q (6, rad).");
  m.def(
      "joint_origins",
      [](const robot::UrModel& model, const std::vector<double>& q) {
        const auto o = robot::joint_origins(model, joints_of(q, "joint_origins"));
        Eigen::Matrix<double, 7, 3, Eigen::RowMajor> P;
        for (int k = 0; k < 7; ++k) P.row(k) = o[static_cast<size_t>(k)].transpose();
        return P;
      },
      py::arg("model"), py::arg("q"), "The base, the six joints' origins and the flange in the base frame (7, 3).");
  m.def(
      "inverse_kinematics",
      [](const robot::UrModel& model, const Eigen::Matrix4d& X_BT, double q6_hint) {
        return robot::inverse_kinematics(model, to_pose(X_BT, "inverse_kinematics: X_BT"), q6_hint);
      },
      py::arg("model"), py::arg("X_BT"), py::arg("q6_hint") = 0.0, "Every joint solution (up to 8) reaching the flange pose X_BT.");

  py::class_<robot::EmulatedUr>(m, "EmulatedUr", "The emulated UR: joint moves with trapezoidal timing, collision checks (Scenario.robot()).")
      .def_property_readonly("joints", [](const robot::EmulatedUr& r) { return r.joints(); })
      .def_property_readonly("flange_pose", [](const robot::EmulatedUr& r) { return from_pose(r.flange_pose()); }, "X_WF")
      .def("plan_camera", [](const robot::EmulatedUr& r, const Eigen::Matrix4d& X_WC) { return move_dict(r.plan_camera(to_pose(X_WC, "plan_camera: X_WC"))); },
           py::arg("X_WC"), "The move that would bring the camera to X_WC: ok, reason, duration (s), waypoints; the robot stays.")
      .def("move_camera", [](robot::EmulatedUr& r, const Eigen::Matrix4d& X_WC) { return move_dict(r.move_camera(to_pose(X_WC, "move_camera: X_WC"))); },
           py::arg("X_WC"), "Moves the camera to X_WC (as plan_camera, then done).")
      .def("move_j", [](robot::EmulatedUr& r, const std::vector<double>& q) { return move_dict(r.move_j(joints_of(q, "move_j"))); }, py::arg("q"))
      .def("move_j_time", [](const robot::EmulatedUr& r, const std::vector<double>& a, const std::vector<double>& b) {
        return r.move_j_time(joints_of(a, "move_j_time"), joints_of(b, "move_j_time"));
      }, py::arg("a"), py::arg("b"), "s, the moveJ from a to b.")
      .def_property_readonly("model", &robot::EmulatedUr::model);

  // --- ground truth and camera ----------------------------------------
  py::class_<process::GroundTruth, std::shared_ptr<process::GroundTruth>>(m, "GroundTruth", "Temperatures of the truth at any point and time.")
      .def("temperature", &process::GroundTruth::temperature, py::arg("p_WP"), py::arg("t"), "K (NaN where nothing is).")
      .def("temperatures", &process::GroundTruth::temperatures, py::arg("p_WP"), py::arg("t"), py::call_guard<py::gil_scoped_release>())
      .def_property_readonly("start_time", &process::GroundTruth::start_time)
      .def_property_readonly("end_time", &process::GroundTruth::end_time);
  py::class_<process::TableGroundTruth, process::GroundTruth, std::shared_ptr<process::TableGroundTruth>>(
      m, "TableGroundTruth", "A ground-truth table (HDF5, `fieldsense simulate`): nodes, activation times, frames.")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def_property_readonly("times", [](const process::TableGroundTruth& g) {
        return Eigen::Map<const Eigen::VectorXd>(g.times().data(), static_cast<Eigen::Index>(g.times().size())).eval();
      }, "s, one per frame.")
      .def_property_readonly("nodes", &process::TableGroundTruth::nodes, py::return_value_policy::reference_internal, "(n, 3), m.")
      .def_property_readonly("activation_time", [](const process::TableGroundTruth& g) {
        return Eigen::Map<const Eigen::VectorXd>(g.activation_time().data(), static_cast<Eigen::Index>(g.activation_time().size())).eval();
      }, "s per node (when its cell is born).")
      .def_property_readonly("complete", &process::TableGroundTruth::complete)
      .def_property_readonly("config_yaml", &process::TableGroundTruth::config_yaml)
      .def("frame", [](const process::TableGroundTruth& g, long f) {
        std::vector<float> v = g.frame(f);
        return py::array_t<float>(static_cast<py::ssize_t>(v.size()), v.data());
      }, py::arg("f"), "The nodes' temperatures in frame f, K (float32).");

  py::class_<camera::ThermalFrame, std::shared_ptr<camera::ThermalFrame>>(m, "ThermalFrame", "One IR frame: kelvin (height, width) float32.")
      .def_readonly("width", &camera::ThermalFrame::width)
      .def_readonly("height", &camera::ThermalFrame::height)
      .def_readonly("time", &camera::ThermalFrame::time)
      .def_readonly("offset", &camera::ThermalFrame::offset)
      .def_readonly("saturated", &camera::ThermalFrame::saturated)
      .def_property_readonly("X_WC", [](const camera::ThermalFrame& f) { return from_pose(f.X_WC); })
      .def_property_readonly("kelvin", [](py::object self) {
        const auto& f = self.cast<const camera::ThermalFrame&>();
        return view<float>(f.kelvin.data(), {f.height, f.width}, self);
      }, "K per pixel (NaN: nothing hit), a read-only view of the frame's memory.");

  py::class_<IrCamera>(m, "IrCamera", "The emulated IR camera of a scenario (Scenario.camera(truth)).")
      .def_property_readonly("intrinsics", [](const IrCamera& c) { return c.camera->intrinsics(); })
      .def("capture", [](IrCamera& c, const Eigen::Matrix4d& X_WC, double t) {
        c.X_WC = to_pose(X_WC, "IrCamera.capture: X_WC");
        py::gil_scoped_release release;
        return std::make_shared<camera::ThermalFrame>(c.camera->capture(t));
      }, py::arg("X_WC"), py::arg("t"), "Renders the truth at time t seen from X_WC, with the camera's noise and range.")
      .def("measurement", [](const IrCamera& c, const camera::ThermalFrame& frame, const geometry::Vertices& p_WP,
                             const sensing::Observation& seen, int footprint_radius) {
        const camera::Measurement meas = camera::assemble_measurement(frame, c.camera->intrinsics(), p_WP, seen, c.options, footprint_radius);
        return py::make_tuple(meas.indices, meas.z, meas.variance, meas.saturated);
      }, py::arg("frame"), py::arg("p_WP"), py::arg("seen"), py::arg("footprint_radius") = 0,
         "The frame's pixels mapped to the seen points: (indices, z K, variance K², saturated points dropped).");

  // --- scenario and experiment -----------------------------------------
  py::class_<Scenario>(m, "Scenario", "A scenario as `fieldsense run` reads it: None (the default), a YAML path or a dict, with --set overrides.")
      .def(py::init(&make_scenario), py::arg("config") = py::none(), py::arg("overrides") = std::vector<std::string>{})
      .def_property_readonly("name", [](const Scenario& s) { return s.config.name; })
      .def_property_readonly("yaml", [](const Scenario& s) { return to_yaml(s.config); }, "The fully resolved config.")
      .def_property_readonly("points", [](const Scenario& s) -> const geometry::ControlPointSet& { return s.part->points(); },
                             py::return_value_policy::reference_internal, "Every control point of the part.")
      .def_property_readonly("end_time", [](const Scenario& s) { return s.part->end_time(); })
      .def_property_readonly("init_end", [](const Scenario& s) { return s.part->init_end(); })
      .def_property_readonly("dt", [](const Scenario& s) { return s.config.model.dt; })
      .def_property_readonly("truth_file", [](const Scenario& s) {
        return s.config.ground_truth.file.empty() ? ground_truth_cache_file(s.config) : s.config.ground_truth.file;
      }, "The ground-truth table the run reads (ground_truth.file, or the cached simulation's file).")
      .def("present", [](const Scenario& s, int id, double t) { return s.part->present(id, t); }, py::arg("id"), py::arg("t"))
      .def("exterior", [](const Scenario& s, int id, double t) { return s.part->exterior(id, t); }, py::arg("id"), py::arg("t"))
      .def("normal", [](const Scenario& s, int id, double t) { return Eigen::Vector3d(s.part->normal(id, t).transpose()); }, py::arg("id"), py::arg("t"))
      .def("surface", [](const Scenario& s, double t) { return s.part->surface(t); }, py::arg("t"), "The part's exposed surface at t.")
      .def("scene", [](const Scenario& s, double t) {
        return std::const_pointer_cast<sensing::RaycastScene>(raycast_scene_at(*s.part, s.part->geometry_time(t)));
      }, py::arg("t"), "The ray-casting scene at t (surface and Robot A's torch).")
      .def("make_model", [](const Scenario& s) { return s.part->make_model(); }, py::keep_alive<0, 1>(), "The scenario's heat model.")
      .def("make_filter", [](const Scenario& s) { return make_state_filter(s.config); }, "A filter of filter.kind with its options.")
      .def("robot", [](const Scenario& s) { return std::make_unique<robot::EmulatedUr>(robot_options(s.config, *s.part)); },
           "The emulated UR at the scenario's base, at home, with the cell kept out.")
      .def("ground_truth", [](const Scenario& s, bool quiet) {
        std::ostringstream log;
        std::shared_ptr<const process::GroundTruth> g;
        {
          py::gil_scoped_release release;
          g = scenario_ground_truth(s.config, log, quiet);
        }
        return std::const_pointer_cast<process::GroundTruth>(g);
      }, py::arg("quiet") = true, "The cached ground truth, simulated (and cached) first if it is not there.")
      .def("camera", [](const Scenario& s, std::shared_ptr<process::GroundTruth> truth) {
        auto c = std::make_unique<IrCamera>();
        c->part = s.part;
        c->options = camera_options(s.config);
        IrCamera* raw = c.get();
        const std::shared_ptr<const ScenarioPart> part = s.part;
        c->camera = std::make_unique<camera::EmulatedIrCamera>(
            c->options, std::move(truth), [part](double t) { return raycast_scene_at(*part, part->geometry_time(t)); },
            [raw] { return raw->X_WC; });
        return c;
      }, py::arg("truth"), "The emulated IR camera over a ground truth, seeded by run.seed.");
  m.def("scenario_defaults", [] { return to_yaml(load_scenario("")); }, "The default scenario's resolved YAML.");

  m.def(
      "run",
      [](const py::object& config, std::optional<std::string> output, const std::vector<std::string>& overrides, double until,
         bool overwrite) {
        const Scenario s = make_scenario(config, overrides);
        const std::string dir = output ? *output : "runs/" + utc_stamp() + "-" + s.config.name;
        RunSummary summary;
        {
          py::gil_scoped_release release;
          check_run_directory(dir, false, overwrite);
          std::ostringstream log;
          const auto truth = scenario_ground_truth(s.config, log, true);
          RunControl control;
          control.until = until;
          control.overwrite = overwrite;
          summary = run_experiment(s.config, dir, truth, {}, {}, control);
        }
        py::dict d = run_files(summary.directory);
        d["complete"] = summary.complete;
        d["simulated_seconds"] = summary.simulated_seconds;
        d["wall_seconds"] = summary.wall_seconds;
        d["captures"] = summary.captures;
        return d;
      },
      py::arg("config") = py::none(), py::arg("output") = py::none(), py::arg("overrides") = std::vector<std::string>{},
      py::arg("until") = 0.0, py::arg("overwrite") = false,
      "`fieldsense run`: the experiment into a run directory; returns its files' paths and the run's counts.");
}

}  // namespace fieldsense::python
