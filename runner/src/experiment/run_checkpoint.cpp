#include "experiment/run_checkpoint.h"

#include <filesystem>
#include <sstream>

#include "fieldsense/error.h"
#include "io/hdf5_util.h"

namespace fieldsense::runner {
namespace {
using namespace h5;
using SpMat = Eigen::SparseMatrix<double>;

constexpr const char* kFormat = "fieldsense-run-checkpoint";
constexpr int kFormatVersion = 1;

std::vector<double> as_vector(const double* p, Eigen::Index n) { return std::vector<double>(p, p + n); }

void write_doubles(hid_t f, const char* name, const std::vector<double>& v) {
  write_1d(f, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, nullptr);
}
void write_ints(hid_t f, const char* name, const std::vector<int>& v) {
  write_1d(f, name, H5T_STD_I32LE, H5T_NATIVE_INT, v, nullptr);
}
void write_string(hid_t f, const char* name, const std::string& s) {
  write_1d(f, name, H5T_STD_U8LE, H5T_NATIVE_UCHAR, std::vector<unsigned char>(s.begin(), s.end()), nullptr);
}

// name/{colptr,rowind,values} and the shape as attributes.
void write_sparse(hid_t f, const char* name, SpMat A) {
  A.makeCompressed();
  const hid_t g =
      h5id(H5Gcreate2(f, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), f, std::string("creating group ") + name);
  const H5Closer g_closer(g, H5Gclose);
  attr_double(g, "rows", static_cast<double>(A.rows()));
  attr_double(g, "cols", static_cast<double>(A.cols()));
  write_ints(g, "colptr", std::vector<int>(A.outerIndexPtr(), A.outerIndexPtr() + A.outerSize() + 1));
  write_ints(g, "rowind", std::vector<int>(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros()));
  write_doubles(g, "values", as_vector(A.valuePtr(), A.nonZeros()));
}

class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {
    if (!std::filesystem::exists(path))
      throw InputError(path + ": no such file (a run writes its checkpoint after its first captures)");
    {
      const QuietErrors quiet;
      f_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    }
    if (f_ < 0) throw InputError(path + ": not an HDF5 file");
    std::string format;
    try {
      format = read_attr_string(f_, "format");
    } catch (const InputError&) {
      format.clear();
    }
    if (format != kFormat) {
      H5Fclose(f_);  // the destructor does not run for a constructor that throws
      throw InputError(path + ": not a fieldsense run checkpoint (attribute format)");
    }
  }
  ~Reader() { H5Fclose(f_); }
  hid_t file() const { return f_; }
  template <typename T>
  std::vector<T> vec(hid_t loc, const char* name, hid_t mem) const {
    if (H5Lexists(loc, name, H5P_DEFAULT) <= 0) throw InputError(path_ + ": dataset " + name + " is missing");
    return read_all<T>(loc, name, mem, static_cast<size_t>(extent(loc, path_, name, 1)[0]));
  }
  std::vector<double> doubles(const char* name, hid_t loc = -1) const {
    return vec<double>(loc < 0 ? f_ : loc, name, H5T_NATIVE_DOUBLE);
  }
  std::vector<int> ints(const char* name, hid_t loc = -1) const {
    return vec<int>(loc < 0 ? f_ : loc, name, H5T_NATIVE_INT);
  }
  std::string string(const char* name) const {
    const auto v = vec<unsigned char>(f_, name, H5T_NATIVE_UCHAR);
    return std::string(v.begin(), v.end());
  }
  double scalar(const char* name) const {
    if (H5Lexists(f_, name, H5P_DEFAULT) <= 0) throw InputError(path_ + ": dataset " + name + " is missing");
    return read_scalar(f_, name);
  }
  bool has(const char* name) const { return H5Lexists(f_, name, H5P_DEFAULT) > 0; }
  SpMat sparse(const char* name) const {
    if (!has(name)) throw InputError(path_ + ": group " + name + " is missing");
    const hid_t g = h5id(H5Gopen2(f_, name, H5P_DEFAULT), f_, std::string("opening group ") + name);
    const H5Closer g_closer(g, H5Gclose);
    double rows = 0, cols = 0;
    for (auto [key, out] : {std::pair{"rows", &rows}, std::pair{"cols", &cols}}) {
      const hid_t a = H5Aopen(g, key, H5P_DEFAULT);
      const H5Closer a_closer(a, H5Aclose);
      if (a < 0 || H5Aread(a, H5T_NATIVE_DOUBLE, out) < 0)
        throw InputError(path_ + ": " + name + " has no attribute " + key);
    }
    const std::vector<int> p = ints("colptr", g), i = ints("rowind", g);
    const std::vector<double> v = doubles("values", g);
    const auto c = static_cast<Eigen::Index>(cols), r = static_cast<Eigen::Index>(rows);
    if (static_cast<Eigen::Index>(p.size()) != c + 1 || p.front() != 0 ||
        p.back() != static_cast<int>(i.size()) || i.size() != v.size())
      throw InputError(path_ + ": " + name + " is not a compressed-column matrix of " + std::to_string(r) +
                       " × " + std::to_string(c));
    for (size_t k = 0; k + 1 < p.size(); ++k)
      if (p[k + 1] < p[k])
        throw InputError(path_ + ": " + name + "/colptr decreases at column " + std::to_string(k));
    for (int row : i)
      if (row < 0 || row >= r)
        throw InputError(path_ + ": " + name + "/rowind has row " + std::to_string(row) + " outside 0…" +
                         std::to_string(r - 1));
    SpMat A(r, c);
    A.reserve(static_cast<Eigen::Index>(v.size()));
    std::copy(p.begin(), p.end(), A.outerIndexPtr());
    A.resizeNonZeros(static_cast<Eigen::Index>(v.size()));
    std::copy(i.begin(), i.end(), A.innerIndexPtr());
    std::copy(v.begin(), v.end(), A.valuePtr());
    return A;
  }

 private:
  std::string path_;
  hid_t f_ = -1;
};

Eigen::VectorXd to_eigen(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace

void write_run_checkpoint(const std::string& path, const RunState& c) {
  const std::string tmp = path + ".tmp";
  const hid_t f = create_file(tmp);
  if (f < 0) throw InputError(tmp + ": cannot create");
  try {
    attr_string(f, "format", kFormat);
    attr_double(f, "format_version", kFormatVersion);
    write_scalar(f, "t", c.loop.t);
    write_scalar(f, "steps", static_cast<double>(c.loop.steps));
    write_scalar(f, "captures", static_cast<double>(c.loop.captures));
    write_scalar(f, "metrics_rows", static_cast<double>(c.loop.metrics_rows));
    write_doubles(f, "sums", std::vector<double>(c.loop.sums.begin(), c.loop.sums.end()));
    write_scalar(f, "sum_rows", static_cast<double>(c.loop.sum_rows));
    write_scalar(f, "max_lateness", c.loop.max_lateness);
    write_scalar(f, "horizon", c.loop.horizon);
    write_scalar(f, "wall_seconds", c.wall_seconds);
    write_sparse(f, "last_M", c.loop.last_M);
    write_doubles(f, "last_W", as_vector(c.loop.last_W.data(), c.loop.last_W.size()));
    write_doubles(f, "capture_times", c.capture_times);
    write_doubles(f, "error_budget", c.budget);
    write_doubles(f, "last_measured", c.loop.last_measured);
    write_scalar(f, "last_capture", c.loop.last_capture);
    write_ints(f, "model_active", c.model.active);
    std::string names;
    for (const auto& [name, v] : c.model.values) {
      names += (names.empty() ? "" : "\n") + name;
      write_doubles(f, ("model_" + name).c_str(), as_vector(v.data(), v.size()));
    }
    write_string(f, "model_values", names);
    const filter::FilterState& b = c.filter;
    write_string(f, "filter_kind", b.kind);
    write_string(f, "config_hash", c.config_hash);
    write_doubles(f, "mean", as_vector(b.mean.data(), b.mean.size()));
    if (b.kind == "dense") {
      write_doubles(f, "covariance", as_vector(b.covariance.data(), b.covariance.size()));
    } else if (b.kind == "ensemble") {
      write_doubles(f, "anomalies", as_vector(b.covariance.data(), b.covariance.size()));
      write_sparse(f, "graph", b.information);
      write_string(f, "random_state", b.random_state);
    } else if (b.kind == "lowrank") {
      write_doubles(f, "deficit", as_vector(b.covariance.data(), b.covariance.size()));
      write_sparse(f, "step_matrix", b.information);
      write_doubles(f, "step_noise", as_vector(b.noise.data(), b.noise.size()));
      write_doubles(f, "reference", as_vector(b.reference.data(), b.reference.size()));
      write_string(f, "random_state", b.random_state);
    } else {
      write_sparse(f, "information", b.information);
    }
    write_doubles(f, "parameters", as_vector(b.parameters.data(), b.parameters.size()));
    write_doubles(f, "parameter_covariance", as_vector(b.parameter_covariance.data(), b.parameter_covariance.size()));
    write_doubles(f, "sensitivity", as_vector(b.sensitivity.data(), b.sensitivity.size()));
    write_doubles(f, "noise_adaptation", as_vector(c.noise.data(), c.noise.size()));
    write_string(f, "camera_noise", c.camera_noise);
    write_string(f, "policy_rng", c.policy_rng);
    write_doubles(f, "joints", std::vector<double>(c.joints.begin(), c.joints.end()));
    write_doubles(f, "policy_state", c.policy_state);
    if (!c.static_poses.empty()) write_doubles(f, "static_poses", c.static_poses);
    for (size_t k = 0; k < c.static_camera_noise.size(); ++k) {
      const std::string name = "static_camera_noise_" + std::to_string(k);
      write_string(f, name.c_str(), c.static_camera_noise[k]);
    }
    if (c.loop.current_view) write_doubles(f, "current_view", as_vector(c.loop.current_view->matrix().data(), 16));
  } catch (const std::exception& e) {
    H5Fclose(f);
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw IoError(tmp + ": " + e.what() + " (a full disk or a file-size limit?); the previous checkpoint " + path + " stays");
  }
  if (H5Fclose(f) < 0) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw IoError(tmp + ": closing failed (a full disk or a file-size limit?); the previous checkpoint " + path + " stays");
  }
  std::filesystem::rename(tmp, path);
}

std::string hex_hash(const std::string& s) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

RunState read_run_checkpoint(const std::string& path) {
  const Reader r(path);
  RunState c;
  c.loop.t = r.scalar("t");
  c.loop.steps = static_cast<long>(r.scalar("steps"));
  c.loop.captures = static_cast<long>(r.scalar("captures"));
  c.loop.metrics_rows = static_cast<long>(r.scalar("metrics_rows"));
  const std::vector<double> sums = r.doubles("sums");
  if (sums.size() != c.loop.sums.size())
    throw InputError(path + ": sums has " + std::to_string(sums.size()) + " entries, expected 5");
  std::copy(sums.begin(), sums.end(), c.loop.sums.begin());
  c.loop.sum_rows = static_cast<long>(r.scalar("sum_rows"));
  c.loop.max_lateness = r.scalar("max_lateness");
  c.loop.horizon = r.scalar("horizon");
  c.wall_seconds = r.scalar("wall_seconds");
  c.loop.last_M = r.sparse("last_M");
  c.loop.last_W = to_eigen(r.doubles("last_W"));
  c.capture_times = r.doubles("capture_times");
  if (r.has("error_budget")) {
    c.budget = r.doubles("error_budget");
    c.loop.last_measured = r.doubles("last_measured");
    c.loop.last_capture = r.scalar("last_capture");
  }
  c.model.active = r.ints("model_active");
  if (r.has("model_values")) {
    std::istringstream names(r.string("model_values"));
    for (std::string name; std::getline(names, name);)
      if (!name.empty()) c.model.values[name] = to_eigen(r.doubles(("model_" + name).c_str()));
  } else {  // checkpoints without the list: the AM model's values, its counters as scalars
    c.model.values["next"] = Eigen::VectorXd::Constant(1, r.scalar("model_next"));
    c.model.values["top_layer"] = Eigen::VectorXd::Constant(1, r.scalar("model_top_layer"));
    c.model.values["boundary_T"] = to_eigen(r.doubles("model_boundary_T"));
  }
  filter::FilterState& b = c.filter;
  b.kind = r.string("filter_kind");
  if (r.has("config_hash")) c.config_hash = r.string("config_hash");
  b.mean = to_eigen(r.doubles("mean"));
  const auto n = b.mean.size();
  if (static_cast<Eigen::Index>(c.model.active.size()) != n)
    throw InputError(path + ": mean has " + std::to_string(n) + " entries, model_active " +
                     std::to_string(c.model.active.size()));
  if (b.kind == "dense") {
    const std::vector<double> P = r.doubles("covariance");
    if (static_cast<Eigen::Index>(P.size()) != n * n)
      throw InputError(path + ": covariance has " + std::to_string(P.size()) + " entries, expected " +
                       std::to_string(n * n));
    b.covariance = Eigen::Map<const Eigen::MatrixXd>(P.data(), n, n);
  } else if (b.kind == "sparse") {
    b.information = r.sparse("information");
  } else if (b.kind == "ensemble") {
    const std::vector<double> A = r.doubles("anomalies");
    if (n == 0 || A.size() % static_cast<size_t>(n) != 0)
      throw InputError(path + ": anomalies has " + std::to_string(A.size()) + " entries, not a multiple of the state's " +
                       std::to_string(n));
    b.covariance = Eigen::Map<const Eigen::MatrixXd>(A.data(), n, static_cast<Eigen::Index>(A.size()) / n);
    b.information = r.sparse("graph");
    b.random_state = r.string("random_state");
  } else if (b.kind == "lowrank") {
    const std::vector<double> U = r.doubles("deficit"), ref = r.doubles("reference");
    if (U.size() % static_cast<size_t>(n + 1) != 0 || static_cast<Eigen::Index>(ref.size()) != 2 * n)
      throw InputError(path + ": deficit has " + std::to_string(U.size()) + " entries (expected a multiple of " + std::to_string(n + 1) +
                       ") and reference " + std::to_string(ref.size()) + " (expected " + std::to_string(2 * n) + ")");
    b.covariance = Eigen::Map<const Eigen::MatrixXd>(U.data(), n + 1, static_cast<Eigen::Index>(U.size()) / (n + 1));
    b.reference = Eigen::Map<const Eigen::MatrixXd>(ref.data(), n, 2);
    b.information = r.sparse("step_matrix");
    b.noise = to_eigen(r.doubles("step_noise"));
    b.random_state = r.string("random_state");
  } else {
    throw InputError(path + ": filter_kind = " + b.kind + ", expected sparse, dense, ensemble or lowrank");
  }
  b.sensitivity = Eigen::MatrixXd(n, 0);  // no parameters
  if (r.has("parameters")) {
    b.parameters = to_eigen(r.doubles("parameters"));
    const auto p = b.parameters.size();
    const std::vector<double> P = r.doubles("parameter_covariance"), U = r.doubles("sensitivity");
    if (static_cast<Eigen::Index>(P.size()) != p * p || static_cast<Eigen::Index>(U.size()) != p * n)
      throw InputError(path + ": parameter_covariance (" + std::to_string(P.size()) + ") or sensitivity (" + std::to_string(U.size()) +
                       ") entries do not fit " + std::to_string(p) + " parameters and " + std::to_string(n) + " state variables");
    b.parameter_covariance = Eigen::Map<const Eigen::MatrixXd>(P.data(), p, p);
    b.sensitivity = Eigen::Map<const Eigen::MatrixXd>(U.data(), n, p);
  }
  if (r.has("noise_adaptation")) c.noise = to_eigen(r.doubles("noise_adaptation"));
  c.camera_noise = r.string("camera_noise");
  c.policy_rng = r.string("policy_rng");
  const std::vector<double> q = r.doubles("joints");
  if (q.size() != 6)
    throw InputError(path + ": joints has " + std::to_string(q.size()) + " entries, expected 6");
  std::copy(q.begin(), q.end(), c.joints.begin());
  if (r.has("policy_state")) c.policy_state = r.doubles("policy_state");
  else if (r.has("fixed_pose")) c.policy_state = r.doubles("fixed_pose");  // older checkpoints: the fixed policy's pose
  if (r.has("static_poses")) {
    c.static_poses = r.doubles("static_poses");
    if (c.static_poses.size() % 16 != 0)
      throw InputError(path + ": static_poses has " + std::to_string(c.static_poses.size()) + " entries, expected 16 per camera");
  }
  for (size_t k = 0;; ++k) {
    const std::string name = "static_camera_noise_" + std::to_string(k);
    if (!r.has(name.c_str())) break;
    c.static_camera_noise.push_back(r.string(name.c_str()));
  }
  if (r.has("current_view")) {
    const std::vector<double> m = r.doubles("current_view");
    if (m.size() != 16) throw InputError(path + ": current_view has " + std::to_string(m.size()) + " entries, expected 16");
    c.loop.current_view = Eigen::Isometry3d(Eigen::Map<const Eigen::Matrix4d>(m.data()));
  }
  return c;
}

}  // namespace fieldsense::runner
