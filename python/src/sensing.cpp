// fieldsense.sensing: the pinhole camera (optical frame: z along the view,
// x right, y down), what a camera pose sees of the control points (ray
// casting with Embree, or the paper's half-space rule), and observation
// matrices. Poses are 4 × 4 arrays X_WC (camera in world).
#include "common.h"
#include "fieldsense/sensing/camera.h"
#include "fieldsense/sensing/visibility.h"

namespace fieldsense::python {

using namespace sensing;

void bind_sensing(py::module_& m) {
  py::class_<PinholeCamera>(m, "PinholeCamera", "Intrinsics: width, height (px), fx, fy, cx, cy (px), near, far (m).")
      .def(py::init([](int width, int height, double hfov_deg, double vfov_deg, double near, double far) {
             PinholeCamera c = PinholeCamera::from_fov(width, height, hfov_deg, vfov_deg, near, far);
             c.validate();
             return c;
           }),
           py::arg("width") = 382, py::arg("height") = 288, py::arg("hfov_deg") = 53.0, py::arg("vfov_deg") = 38.0,
           py::arg("near") = 0.1, py::arg("far") = 2.0, "From the fields of view (the IR camera's by default).")
      .def_readonly("width", &PinholeCamera::width)
      .def_readonly("height", &PinholeCamera::height)
      .def_readonly("fx", &PinholeCamera::fx)
      .def_readonly("fy", &PinholeCamera::fy)
      .def_readonly("cx", &PinholeCamera::cx)
      .def_readonly("cy", &PinholeCamera::cy)
      .def_readonly("near", &PinholeCamera::near)
      .def_readonly("far", &PinholeCamera::far)
      .def("project", &PinholeCamera::project, py::arg("p_CP"), "Pixel (u, v) of a point in the camera frame, None outside the image.")
      .def("ray", &PinholeCamera::ray, py::arg("u"), py::arg("v"), "Unit ray through pixel (u, v), camera frame.");

  m.def(
      "look_at",
      [](const Eigen::Vector3d& p_WE, const Eigen::Vector3d& p_WT, const Eigen::Vector3d& up_W) { return from_pose(look_at(p_WE, p_WT, up_W)); },
      py::arg("p_WE"), py::arg("p_WT"), py::arg("up_W") = Eigen::Vector3d::UnitZ(), "X_WC of a camera at p_WE looking at p_WT.");

  py::class_<Observation>(m, "Observation", "What a view sees: point indices (ascending) and each one's measurement variance, K².")
      .def(py::init([](std::vector<int> indices, Eigen::VectorXd variance) {
             if (static_cast<Eigen::Index>(indices.size()) != variance.size())
               throw InputError("Observation: " + std::to_string(indices.size()) + " indices but " + std::to_string(variance.size()) + " variances");
             return Observation{std::move(indices), std::move(variance)};
           }),
           py::arg("indices"), py::arg("variance"))
      .def_readonly("indices", &Observation::indices)
      .def_readonly("variance", &Observation::variance)
      .def("__len__", [](const Observation& o) { return o.indices.size(); });

  py::class_<RaycastScene, std::shared_ptr<RaycastScene>>(m, "RaycastScene", "An Embree scene of the part's surface and occluders.")
      .def(py::init([](const geometry::TriangleMesh& mesh, const std::vector<geometry::TriangleMesh>& occluders) {
             return std::make_shared<RaycastScene>(mesh, occluders);
           }),
           py::arg("mesh"), py::arg("occluders") = std::vector<geometry::TriangleMesh>{})
      .def("first_hit", &RaycastScene::first_hit, py::arg("origin"), py::arg("dir"), py::arg("t_near"), py::arg("t_far"),
           "Distance to the first surface along the ray, inf if none.");

  m.def(
      "raycast_visibility",
      [](const RaycastScene& scene, const geometry::Vertices& p_WP, const geometry::Vertices& normal_W, const Eigen::Matrix4d& X_WC,
         const PinholeCamera& camera, const py::kwargs& kw) {
        RaycastOptions o;
        read_kwargs(kw, "sensing", [&](runner::ConfigReader& r) {
          RaycastOptions::fields(r, o);
          NoiseModel::fields(r, o.noise);
        });
        const Eigen::Isometry3d X = to_pose(X_WC, "raycast_visibility: X_WC");
        py::gil_scoped_release release;
        return raycast_visibility(scene, p_WP, normal_W, X, camera, o);
      },
      py::arg("scene"), py::arg("p_WP"), py::arg("normal_W"), py::arg("X_WC"), py::arg("camera") = PinholeCamera::ir_default(),
      "The points a camera at X_WC sees (in the frustum, facing it within max_incidence_deg, not occluded) and their\n"
      "variances; keyword arguments are the config's sensing.* keys (max_incidence_deg, surface_tolerance, sigma).");
  m.def("paper_from_optical", [](const Eigen::Matrix4d& X_WC) { return from_pose(paper_from_optical(to_pose(X_WC, "paper_from_optical: X_WC"))); },
        py::arg("X_WC"), "The paper's sensor frame S (x along the view) of an optical camera pose.");
  m.def("optical_from_paper", [](const Eigen::Matrix4d& X_WS) { return from_pose(optical_from_paper(to_pose(X_WS, "optical_from_paper: X_WS"))); },
        py::arg("X_WS"), "The optical camera pose of the paper's sensor frame.");
  m.def(
      "paper_visibility",
      [](const geometry::Vertices& p_WP, const Eigen::Matrix4d& X_WS, double gbar) { return paper_visibility(p_WP, to_pose(X_WS, "paper_visibility: X_WS"), gbar); },
      py::arg("p_WP"), py::arg("X_WS"), py::arg("gbar") = 0.1, "The paper's visibility rule (Eq. 8) for a sensor pose in its own frame convention.");
  m.def("observation_matrix", &observation_matrix, py::arg("indices"), py::arg("n"), "C: one row per index, a 1 in its column (scipy.sparse).");
}

}  // namespace fieldsense::python
