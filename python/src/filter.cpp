// fieldsense.filter: every filter kind behind one interface — predict,
// update, marginal variances, covariance blocks, NEES, snapshots — and
// checkpoints as bytes. A filter's mean comes out as a copy (its vector is
// reallocated when the state changes size, which would leave a view
// dangling); a snapshot's, which never changes, as a view.
#include <cstring>

#include "common.h"
#include "fieldsense/filter/filter.h"

namespace fieldsense::python {

using namespace filter;

namespace {

// A checkpoint as bytes: a header line, then each FilterState field as
// (rows, cols, data) little-endian, in declaration order.
constexpr char kMagic[] = "fieldsense filter state 1\n";

class Writer {
 public:
  void text(const std::string& s) {
    integer(static_cast<int64_t>(s.size()));
    out_.append(s);
  }
  void integer(int64_t v) { out_.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void doubles(const double* p, int64_t n) { out_.append(reinterpret_cast<const char*>(p), static_cast<size_t>(n) * sizeof(double)); }
  void matrix(const Eigen::MatrixXd& A) {
    integer(A.rows()), integer(A.cols());
    doubles(A.data(), A.size());
  }
  void vector(const Eigen::VectorXd& v) { matrix(v); }
  void sparse(Eigen::SparseMatrix<double> A) {
    A.makeCompressed();
    integer(A.rows()), integer(A.cols()), integer(A.nonZeros());
    for (Eigen::Index j = 0; j <= A.cols(); ++j) integer(A.outerIndexPtr()[j]);
    for (Eigen::Index k = 0; k < A.nonZeros(); ++k) integer(A.innerIndexPtr()[k]);
    doubles(A.valuePtr(), A.nonZeros());
  }
  std::string out_ = kMagic;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {
    if (in_.substr(0, sizeof kMagic - 1) != kMagic) throw InputError("filter checkpoint: not a fieldsense filter state (its first bytes differ)");
    at_ = sizeof kMagic - 1;
  }
  int64_t integer(const char* field) {
    int64_t v = 0;
    take(&v, sizeof v, field);
    return v;
  }
  std::string text(const char* field) {
    const int64_t n = count(field, 1);
    std::string s(in_.substr(at_, static_cast<size_t>(n)));
    at_ += static_cast<size_t>(n);
    return s;
  }
  Eigen::MatrixXd matrix(const char* field) {
    const int64_t r = integer(field), c = integer(field);
    if (r < 0 || c < 0) throw InputError(std::string("filter checkpoint: field '") + field + "' has a negative size");
    Eigen::MatrixXd A(r, c);
    take(A.data(), static_cast<size_t>(r * c) * sizeof(double), field);
    return A;
  }
  Eigen::VectorXd vector(const char* field) {
    Eigen::MatrixXd A = matrix(field);
    if (A.cols() != 1 && A.size() != 0) throw InputError(std::string("filter checkpoint: field '") + field + "' is not a vector");
    return Eigen::Map<Eigen::VectorXd>(A.data(), A.size());
  }
  Eigen::SparseMatrix<double> sparse(const char* field) {
    const int64_t r = integer(field), c = integer(field), nnz = integer(field);
    if (r < 0 || c < 0 || nnz < 0 || nnz > r * c) throw InputError(std::string("filter checkpoint: field '") + field + "' has an impossible size");
    std::vector<int64_t> outer(static_cast<size_t>(c + 1)), inner(static_cast<size_t>(nnz));
    take(outer.data(), outer.size() * sizeof(int64_t), field);
    take(inner.data(), inner.size() * sizeof(int64_t), field);
    Eigen::VectorXd values(nnz);
    take(values.data(), static_cast<size_t>(nnz) * sizeof(double), field);
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(static_cast<size_t>(nnz));
    for (int64_t j = 0; j < c; ++j) {
      if (outer[static_cast<size_t>(j)] > outer[static_cast<size_t>(j + 1)] || outer[static_cast<size_t>(j + 1)] > nnz)
        throw InputError(std::string("filter checkpoint: field '") + field + "': column pointers out of order");
      for (int64_t k = outer[static_cast<size_t>(j)]; k < outer[static_cast<size_t>(j + 1)]; ++k) {
        const int64_t i = inner[static_cast<size_t>(k)];
        if (i < 0 || i >= r) throw InputError(std::string("filter checkpoint: field '") + field + "': row index out of range");
        t.emplace_back(static_cast<int>(i), static_cast<int>(j), values[k]);
      }
    }
    Eigen::SparseMatrix<double> A(r, c);
    A.setFromTriplets(t.begin(), t.end());  // explicit zeros of Y's pattern are kept as entries by the sum
    return A;
  }
  void finish() const {
    if (at_ != in_.size()) throw InputError("filter checkpoint: " + std::to_string(in_.size() - at_) + " bytes after the last field");
  }

 private:
  std::string_view in_;
  size_t at_ = 0;
  int64_t count(const char* field, size_t unit) {
    const int64_t n = integer(field);
    if (n < 0 || static_cast<size_t>(n) * unit > in_.size() - at_) throw InputError(std::string("filter checkpoint: truncated in field '") + field + "'");
    return n;
  }
  void take(void* to, size_t bytes, const char* field) {
    if (bytes > in_.size() - at_) throw InputError(std::string("filter checkpoint: truncated in field '") + field + "'");
    std::memcpy(to, in_.data() + at_, bytes);
    at_ += bytes;
  }
};

py::bytes state_bytes(const FilterState& s) {
  Writer w;
  w.text(s.kind);
  w.vector(s.mean);
  w.matrix(s.covariance);
  w.sparse(s.information);
  w.text(s.random_state);
  w.vector(s.noise);
  w.matrix(s.reference);
  w.vector(s.parameters);
  w.matrix(s.parameter_covariance);
  w.matrix(s.sensitivity);
  return py::bytes(w.out_);
}

FilterState state_from(const py::bytes& b) {
  const std::string_view in(PyBytes_AsString(b.ptr()), static_cast<size_t>(PyBytes_Size(b.ptr())));
  Reader r(in);
  FilterState s;
  s.kind = r.text("kind");
  s.mean = r.vector("mean");
  s.covariance = r.matrix("covariance");
  s.information = r.sparse("information");
  s.random_state = r.text("random_state");
  s.noise = r.vector("noise");
  s.reference = r.matrix("reference");
  s.parameters = r.vector("parameters");
  s.parameter_covariance = r.matrix("parameter_covariance");
  s.sensitivity = r.matrix("sensitivity");
  r.finish();
  return s;
}

std::unique_ptr<Filter> make(const std::string& kind, const py::dict& kw) {
  if (kind == "sparse") return std::make_unique<InformationFilter>(options_from<InformationFilterOptions>(kw, "filter"));
  if (kind == "lowrank") return std::make_unique<LowRankFilter>(options_from<LowRankOptions>(kw, "filter"));
  if (kind == "ensemble") return std::make_unique<EnsembleKalmanFilter>(options_from<EnsembleOptions>(kw, "filter"));
  if (kind == "dense") {
    if (!kw.empty()) throw InputError("make_filter('dense'): the dense filter takes no options (got " + py::cast<std::string>(py::repr(kw)) + ")");
    return std::make_unique<DenseKalmanFilter>();
  }
  throw InputError("make_filter: kind '" + kind + "': expected one of `dense`, `ensemble`, `lowrank`, `sparse`");
}

// A snapshot the Python side can hold (the C++ one is a unique pointer to const).
struct Snapshot {
  std::shared_ptr<const BeliefSnapshot> s;
};

using Indices = std::vector<int>;

}  // namespace

void bind_filter(py::module_& m) {
  py::class_<Snapshot>(m, "BeliefSnapshot", "The belief at one instant, independent of the filter's later steps.")
      .def_property_readonly("mean", [](const Snapshot& s) -> const Eigen::VectorXd& { return s.s->mean(); }, py::return_value_policy::reference_internal,
                             "x̂ at the snapshot's instant, K: a read-only view of the snapshot's memory.")
      .def("marginal_variances", [](const Snapshot& s) { return s.s->marginal_variances(); }, py::call_guard<py::gil_scoped_release>())
      .def("nees", [](const Snapshot& s, const Eigen::VectorXd& x) { return s.s->nees(x); }, py::arg("x_true"), py::call_guard<py::gil_scoped_release>());

  py::class_<Filter>(m, "Filter", "The belief N(mean, P) over the state, in the form its kind keeps it.")
      .def_property_readonly("size", &Filter::size)
      .def("__len__", &Filter::size)
      .def_property_readonly("mean", [](const Filter& f) -> Eigen::VectorXd { return f.mean(); },
                             "x̂, K (a copy: the filter's own vector moves when the state changes size; "
                             "snapshot().mean is a view).")
      .def("add_variables", &Filter::add_variables, py::arg("mean"), py::arg("variance"), "Appends independent variables N(mean, variance).")
      .def("remove_variables", &Filter::remove_variables, py::arg("indices"), "Marginalizes the variables at indices (ascending) out.")
      .def("reset_variables", &Filter::reset_variables, py::arg("indices"), py::arg("mean"), py::arg("variance"),
           "Replaces the variables at indices by independent priors, in place.")
      .def("predict", &Filter::predict, py::arg("M"), py::arg("W"), py::arg("mean"), py::call_guard<py::gil_scoped_release>(),
           "P ← M⁻¹(P + diag W)M⁻ᵀ, x̂ ← mean (M: scipy.sparse).")
      .def("update", &Filter::update, py::arg("C"), py::arg("V"), py::arg("z"), py::call_guard<py::gil_scoped_release>(),
           "The measurement z = C x + v, v ~ N(0, diag V) (C: scipy.sparse).")
      .def_property_readonly("update_is_exact", &Filter::update_is_exact)
      .def("marginal_variances", &Filter::marginal_variances, py::call_guard<py::gil_scoped_release>(), "diag P, K².")
      .def("covariance_block", &Filter::covariance_block, py::arg("indices"), py::call_guard<py::gil_scoped_release>(),
           "P restricted to indices, in that order.")
      .def("cross_covariance", &Filter::cross_covariance, py::arg("rows"), py::arg("cols"), py::call_guard<py::gil_scoped_release>(),
           "P restricted to rows × cols, in those orders.")
      .def("log_det_information", &Filter::log_det_information, py::call_guard<py::gil_scoped_release>(), "log det P⁻¹.")
      .def("nees", &Filter::nees, py::arg("x_true"), py::call_guard<py::gil_scoped_release>(),
           "(x − x̂)ᵀ P⁻¹ (x − x̂); NaN entries of x_true are marginalized out.")
      .def("covariance_times", &Filter::covariance_times, py::arg("R"), py::call_guard<py::gil_scoped_release>(), "P R.")
      .def("shift_mean", &Filter::shift_mean, py::arg("delta"))
      .def("clone", &Filter::clone, "An independent copy.")
      .def("snapshot", [](const Filter& f) { return Snapshot{std::shared_ptr<const BeliefSnapshot>(f.snapshot())}; },
           "The belief now, unaffected by later steps.")
      .def("checkpoint", [](const Filter& f) { return state_bytes(f.checkpoint()); }, "The whole filter as bytes (restore, from_checkpoint).")
      .def("restore", [](Filter& f, const py::bytes& b) { f.restore(state_from(b)); }, py::arg("state"),
           "Restores a checkpoint of the same kind.")
      .def_property_readonly("kind", [](const Filter& f) { return f.checkpoint().kind; });

  py::class_<InformationFilter, Filter>(m, "InformationFilter", "The sparse information filter (filter.kind = sparse), CHOLMOD.")
      .def(py::init([](const py::kwargs& kw) { return std::make_unique<InformationFilter>(options_from<InformationFilterOptions>(kw, "filter")); }),
           "Keyword arguments: pattern_rings, padding_rings, compensate, prediction (docs/config.md).")
      .def_property_readonly("information", &InformationFilter::information, "Y = P⁻¹ (scipy.sparse.csc_matrix).")
      .def_property_readonly("summary", [](const InformationFilter& f) {
        const auto& s = f.summary();
        py::dict d;
        d["pattern_rings_used"] = s.pattern_rings_used, d["size"] = s.size, d["information_nonzeros"] = s.information_nonzeros;
        d["factor_nonzeros"] = s.factor_nonzeros, d["factor_flops"] = s.factor_flops;
        d["predict_seconds"] = s.predict_seconds, d["update_seconds"] = s.update_seconds;
        d["pattern_rebuilds"] = s.pattern_rebuilds, d["pattern_seconds"] = s.pattern_seconds;
        return d;
      });
  py::class_<DenseKalmanFilter, Filter>(m, "DenseKalmanFilter", "The exact dense Kalman filter (filter.kind = dense).")
      .def(py::init<>())
      .def_property_readonly("covariance", [](const DenseKalmanFilter& f) -> Eigen::MatrixXd { return f.covariance(); },
                             "P (a copy).");
  py::class_<EnsembleKalmanFilter, Filter>(m, "EnsembleKalmanFilter", "The localized ensemble filter (filter.kind = ensemble).")
      .def(py::init([](const py::kwargs& kw) { return std::make_unique<EnsembleKalmanFilter>(options_from<EnsembleOptions>(kw, "filter")); }),
           "Keyword arguments: ensemble_members, ensemble_radius, ensemble_inflation, ensemble_seed.")
      .def_property_readonly("anomalies", [](const EnsembleKalmanFilter& f) -> Eigen::MatrixXd { return f.anomalies(); },
                             "The members' deviations from the mean, n × N (a copy).");
  py::class_<LowRankFilter, Filter>(m, "LowRankFilter", "The stationary reference minus a low-rank deficit (filter.kind = lowrank).")
      .def(py::init([](const py::kwargs& kw) { return std::make_unique<LowRankFilter>(options_from<LowRankOptions>(kw, "filter")); }),
           "Keyword arguments: lowrank_tolerance, lowrank_max_rank, lowrank_seed.")
      .def_property_readonly("rank", &LowRankFilter::rank)
      .def_property_readonly("summary", [](const LowRankFilter& f) {
        const LowRankSummary s = f.summary();
        py::dict d;
        d["rank"] = s.rank, d["last_increment"] = s.last_increment, d["largest_increment"] = s.largest_increment;
        d["increment_columns"] = s.increment_columns, d["predictions"] = s.predictions;
        d["increment_seconds"] = s.increment_seconds, d["recompress_seconds"] = s.recompress_seconds;
        return d;
      });

  m.def("make_filter", [](const std::string& kind, const py::kwargs& kw) { return make(kind, kw); }, py::arg("kind") = "sparse",
        "A filter of the kind (sparse, dense, ensemble, lowrank); keyword arguments are its filter.* options.");
  m.def(
      "from_checkpoint",
      [](const py::bytes& b, const py::kwargs& kw) {
        FilterState s = state_from(b);
        std::unique_ptr<Filter> f = make(s.kind, kw);
        f->restore(s);
        return f;
      },
      py::arg("state"), "A filter of the checkpoint's kind, restored from it (options as make_filter's).");
  m.def(
      "filter_defaults",
      [](const std::string& kind) -> py::dict {
        if (kind == "sparse") return options_dict(InformationFilterOptions{});
        if (kind == "lowrank") return options_dict(LowRankOptions{});
        if (kind == "ensemble") return options_dict(EnsembleOptions{});
        if (kind == "dense") return py::dict();
        throw InputError("filter_defaults: kind '" + kind + "': expected one of `dense`, `ensemble`, `lowrank`, `sparse`");
      },
      py::arg("kind"), "The filter.* keys of a kind and their defaults.");
}

}  // namespace fieldsense::python
