#include "experiment/run_outputs.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "fieldsense/error.h"
#include "fieldsense/runner/io/vtk_writer.h"
#include "experiment/run_checkpoint.h"

namespace fieldsense::runner {
namespace fs = std::filesystem;

namespace {

std::string vtp_name(long capture) {
  char name[64];
  std::snprintf(name, sizeof name, "belief_%05ld.vtp", capture);
  return name;
}

// The first `lines` lines of a text file (a resumed run's CSVs), read
// only: every output is checked before any is cut back.
std::string first_lines(const std::string& path, long lines) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read for resuming");
  std::string text, line;
  long n = 0;
  while (n < lines && std::getline(in, line)) text += line + "\n", ++n;
  if (n < lines) throw InputError(path + ": " + std::to_string(n) + " lines, the checkpoint needs " + std::to_string(lines));
  return text;
}

// Replaces a file's contents whole (a temporary renamed over it).
void replace_text(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << text;
    out.close();
    check_written(out, tmp);
  }
  fs::rename(tmp, path);
}

void append_line(std::ofstream& out, const std::string& line, const fs::path& p) {
  out << line;
  out.flush();
  check_written(out, p);
}

}  // namespace

void check_written(const std::ostream& s, const fs::path& p) {
  if (!s) throw IoError(p.string() + ": write failed (" + std::strerror(errno) + "; a full disk or a file-size limit?)");
}

RunOutputs::RunOutputs(const fs::path& dir, const geometry::Vertices& points, const std::vector<model::ModelParameter>& parameters,
                       const RunState* resume)
    : dir_(dir), points_(points), with_parameters_(!parameters.empty()) {
  if (resume) {
    // Everything checked first; then cut back (a refused resume leaves the files as they were).
    const std::string metrics_text = first_lines((dir / "metrics.csv").string(), 1 + resume->loop.metrics_rows);
    const std::string views_text = first_lines((dir / "views.csv").string(), 1 + resume->loop.captures);
    const std::string param_text = with_parameters_ ? first_lines((dir / "parameters.csv").string(), 1 + resume->loop.captures) : "";
    belief_ = std::make_unique<BeliefFile>((dir / "belief.h5").string(), points.rows(), static_cast<hsize_t>(resume->loop.captures));
    replace_text(dir / "metrics.csv", metrics_text);
    replace_text(dir / "views.csv", views_text);
    if (with_parameters_) replace_text(dir / "parameters.csv", param_text);
    metrics_.open(dir / "metrics.csv", std::ios::app);
    views_.open(dir / "views.csv", std::ios::app);
    if (with_parameters_) parameters_.open(dir / "parameters.csv", std::ios::app);
    for (size_t k = 0; k < resume->capture_times.size(); ++k) pvd_.emplace_back(resume->capture_times[k], vtp_name(static_cast<long>(k) + 1));
    write_pvd((dir / "belief.pvd").string(), pvd_);
    return;
  }
  metrics_.open(dir / "metrics.csv");
  views_.open(dir / "views.csv");
  metrics_ << "time_s,n_active,max_abs_err_ext_K,mean_abs_err_ext_K,max_abs_err_int_K,mean_abs_err_int_K,mean_var_K2,nees,nees_dof,measured\n";
  views_ << "capture,time_s,policy,x_m,y_m,z_m,rx,ry,rz,q1,q2,q3,q4,q5,q6,travel_time_s,waited_s,predicted_ig,points_observed,points_measured,points_saturated,"
            "nis,nis_dof,innovation_mean_K,innovation_rms_K,predicted_rms_K,noise_scale,torch_noise_scale,measurement_variance_K2,"
            "measurement_error_mean_K,measurement_error_rms_K,moving,static_points_measured,nis_gated,nis_gated_dof\n";
  belief_ = std::make_unique<BeliefFile>((dir / "belief.h5").string(), points);
  if (with_parameters_) {
    // The estimated parameters after each capture: value and standard deviation.
    parameters_.open(dir / "parameters.csv");
    parameters_ << "capture,time_s";
    for (const auto& p : parameters) {
      const std::string key = p.name.substr(p.name.rfind('.') + 1) + (p.unit.empty() ? "" : "_" + p.unit);
      parameters_ << "," << key << "," << key << "_std";
    }
    parameters_ << "\n";
  }
}

RunOutputs::~RunOutputs() = default;

void RunOutputs::metrics_row(const std::string& line) { append_line(metrics_, line, dir_ / "metrics.csv"); }

void RunOutputs::view_row(const ViewRecord& v) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%ld,%.4f,%s,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.4f,%.6g,%zu,%zu,%d,%.6g,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%zu,%.6g,%d\n",
                v.capture, v.t, v.policy.c_str(), v.position.x(), v.position.y(), v.position.z(), v.rotation_vector.x(),
                v.rotation_vector.y(), v.rotation_vector.z(), v.joints[0], v.joints[1], v.joints[2], v.joints[3], v.joints[4],
                v.joints[5], v.travel_time, v.waited, v.predicted_gain, v.points_observed, v.points_measured, v.points_saturated, v.nis,
                v.nis_dof, v.innovation_mean, v.innovation_rms, v.predicted_rms, v.noise_scale, v.torch_noise_scale,
                v.measurement_variance, v.measurement_error_mean, v.measurement_error_rms, v.moving ? 1 : 0, v.static_points_measured, v.nis_gated, v.nis_gated_dof);
  append_line(views_, buf, dir_ / "views.csv");
}

void RunOutputs::parameters_row(long capture, double t, const Eigen::VectorXd& theta, const Eigen::MatrixXd& P_theta) {
  if (!with_parameters_) return;
  std::string line = std::to_string(capture) + ",";
  {
    std::ostringstream ts;
    ts << t;
    line += ts.str();
  }
  for (Eigen::Index k = 0; k < theta.size(); ++k) {
    char v[64];
    std::snprintf(v, sizeof v, ",%.8g,%.6g", theta[k], std::sqrt(P_theta(k, k)));
    line += v;
  }
  append_line(parameters_, line + "\n", dir_ / "parameters.csv");
}

void RunOutputs::belief(long capture, const CaptureBelief& b, const geometry::TriangleMesh& surface, const Eigen::Isometry3d& X_WC,
                        const sensing::PinholeCamera& camera, double frustum_length) {
  belief_->append(b.t, b.mean, b.sd, b.truth);
  VtkPolyData d;
  d.add_mesh(surface);
  const int mesh_points = static_cast<int>(d.points.rows());
  d.add_points(points_);
  // The camera frustum (apex and the four far corners).
  geometry::Vertices fr(5, 3);
  fr.row(0) = X_WC.translation().transpose();
  const double w = camera.width, h = camera.height;
  const double uv[4][2] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  for (int c = 0; c < 4; ++c) fr.row(c + 1) = (X_WC * (frustum_length * camera.ray(uv[c][0], uv[c][1]))).transpose();
  const int f0 = static_cast<int>(d.points.rows());
  d.points.conservativeResize(f0 + 5, 3);
  d.points.bottomRows(5) = fr;
  for (int c = 0; c < 4; ++c) {
    d.lines.push_back({f0, f0 + 1 + c});
    d.lines.push_back({f0 + 1 + c, f0 + 1 + (c + 1) % 4});
  }
  const size_t total = static_cast<size_t>(d.points.rows());
  VtkArray est{"estimate_K", 1, false, std::vector<double>(total, NAN)}, stdv{"std_K", 1, false, std::vector<double>(total, NAN)},
      trv{"truth_K", 1, false, std::vector<double>(total, NAN)}, err{"error_K", 1, false, std::vector<double>(total, NAN)};
  for (size_t i = 0; i < b.mean.size(); ++i) {
    const size_t j = static_cast<size_t>(mesh_points) + i;
    est.values[j] = b.mean[i], stdv.values[j] = b.sd[i], trv.values[j] = b.truth[i];
    err.values[j] = b.mean[i] - b.truth[i];
  }
  d.point_data = {est, stdv, trv, err};
  const std::string name = vtp_name(capture);
  write_vtp((dir_ / name).string(), d);
  pvd_.emplace_back(b.t, name);
  write_pvd((dir_ / "belief.pvd").string(), pvd_);
}

std::vector<double> RunOutputs::capture_times() const {
  std::vector<double> t;
  for (const auto& e : pvd_) t.push_back(e.first);
  return t;
}

void RunOutputs::close_tables() {
  metrics_.close();
  views_.close();
}

void RunOutputs::summary(const std::string& json) {
  std::ofstream out(dir_ / "summary.json");
  append_line(out, json, dir_ / "summary.json");
}

}  // namespace fieldsense::runner
