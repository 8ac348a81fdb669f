#include "experiment/belief_file.h"

#include <algorithm>

#include "fieldsense/error.h"
#include "io/hdf5_util.h"

namespace fieldsense::runner {
using h5::H5Closer;

namespace {

[[noreturn]] void write_failed(const std::string& path, const std::string& what) {
  throw IoError(path + ": " + what + " failed (a full disk or a file-size limit?)");
}

}  // namespace

BeliefFile::BeliefFile(const std::string& path, const geometry::Vertices& points) : path_(path), n_(points.rows()) {
  const h5::QuietErrors quiet;
  file_ = h5::create_file(path);
  if (file_ < 0) throw IoError(path + ": cannot create (no permission, a full disk or a missing directory?)");
  try {
    const hsize_t dims[2] = {static_cast<hsize_t>(n_), 3};
    const hid_t sp = H5Screate_simple(2, dims, nullptr);
    const H5Closer sp_closer(sp, H5Sclose);
    const hid_t pl = H5Pcreate(H5P_DATASET_CREATE);
    const H5Closer pl_closer(pl, H5Pclose);
    const hsize_t chunk[2] = {std::max<hsize_t>(1, std::min<hsize_t>(dims[0], 1 << 16)), 3};
    if (pl < 0 || (n_ > 0 && h5::set_checked_chunks(pl, 2, chunk) < 0)) write_failed(path, "preparing /control_points");
    const hid_t d = H5Dcreate2(file_, "control_points", H5T_IEEE_F64LE, sp, H5P_DEFAULT, pl, H5P_DEFAULT);
    const H5Closer d_closer(d, H5Dclose);
    if (sp < 0 || d < 0) write_failed(path, "creating /control_points");
    if (H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, points.data()) < 0)  // row-major N × 3
      write_failed(path, "writing /control_points");
    extendable("times", 1);
    for (const char* name : {"mean", "std", "truth"}) extendable(name, 2);
    if (H5Fflush(file_, H5F_SCOPE_GLOBAL) < 0) write_failed(path, "flushing");
  } catch (...) {
    H5Fclose(file_);
    throw;
  }
}

BeliefFile::BeliefFile(const std::string& path, Eigen::Index points, hsize_t rows) : path_(path), n_(points), rows_(rows) {
  const h5::QuietErrors quiet;
  file_ = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file_ < 0) throw InputError(path + ": cannot open for resuming (missing, not HDF5 or damaged)");
  try {
    // Every dataset checked (and its rows read: a damaged chunk shows) before any is cut back.
    const char* const names[] = {"times", "mean", "std", "truth"};
    for (const char* name : names) {
      const hid_t d = H5Dopen2(file_, name, H5P_DEFAULT);
      const H5Closer d_closer(d, H5Dclose);
      if (d < 0) throw InputError(path + ": dataset /" + std::string(name) + " is missing or damaged");
      const hid_t sp = H5Dget_space(d);
      const H5Closer sp_closer(sp, H5Sclose);
      hsize_t dims[2] = {0, 0};
      const int rank = sp < 0 ? -1 : H5Sget_simple_extent_dims(sp, dims, nullptr);
      if (rank != (std::string(name) == "times" ? 1 : 2))
        throw InputError(path + ": dataset /" + std::string(name) + " has rank " + std::to_string(rank) + " (damaged?)");
      if (dims[0] < rows || (rank == 2 && dims[1] != static_cast<hsize_t>(n_)))
        throw InputError(path + ": /" + std::string(name) + " has " + std::to_string(dims[0]) + " rows, the checkpoint needs " +
                         std::to_string(rows) + " of " + std::to_string(n_) + " points");
      if (rows > 0) {
        std::vector<double> buf(static_cast<size_t>(rows) * static_cast<size_t>(rank == 2 ? n_ : 1));
        const hsize_t start[2] = {0, 0}, count[2] = {rows, static_cast<hsize_t>(n_)};
        const hid_t ms = H5Screate_simple(rank, count, nullptr);
        const H5Closer ms_closer(ms, H5Sclose);
        if (ms < 0 || H5Sselect_hyperslab(sp, H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
            H5Dread(d, H5T_NATIVE_DOUBLE, ms, sp, H5P_DEFAULT, buf.data()) < 0)
          throw InputError(path + ": the first " + std::to_string(rows) + " rows of /" + std::string(name) +
                           " cannot be read (a damaged or truncated file?)");
      }
    }
    for (const char* name : names) {
      const hid_t d = H5Dopen2(file_, name, H5P_DEFAULT);
      const H5Closer d_closer(d, H5Dclose);
      const hsize_t dims[2] = {rows, static_cast<hsize_t>(n_)};
      if (d < 0 || H5Dset_extent(d, dims) < 0) write_failed(path, "cutting /" + std::string(name) + " back");
    }
    if (H5Fflush(file_, H5F_SCOPE_GLOBAL) < 0) write_failed(path, "flushing");
  } catch (...) {
    H5Fclose(file_);
    throw;
  }
}

BeliefFile::~BeliefFile() {
  if (file_ >= 0) H5Fclose(file_);
}

void BeliefFile::append(double t, const std::vector<double>& mean, const std::vector<double>& sd, const std::vector<double>& truth) {
  const h5::QuietErrors quiet;
  write_row("times", 1, &t);
  write_row("mean", 2, mean.data());
  write_row("std", 2, sd.data());
  write_row("truth", 2, truth.data());
  ++rows_;
  if (H5Fflush(file_, H5F_SCOPE_GLOBAL) < 0) write_failed(path_, "flushing");
}

void BeliefFile::extendable(const char* name, int rank) {
  const hsize_t dims[2] = {0, static_cast<hsize_t>(n_)}, maxd[2] = {H5S_UNLIMITED, static_cast<hsize_t>(n_)};
  const hsize_t chunk[2] = {rank == 1 ? 256u : 1u, static_cast<hsize_t>(std::max<Eigen::Index>(1, n_))};
  const hid_t sp = H5Screate_simple(rank, dims, maxd);
  const H5Closer sp_closer(sp, H5Sclose);
  const hid_t pl = H5Pcreate(H5P_DATASET_CREATE);
  const H5Closer pl_closer(pl, H5Pclose);
  if (sp < 0 || pl < 0 || (rank == 2 && H5Pset_deflate(pl, 4) < 0) || h5::set_checked_chunks(pl, rank, chunk) < 0)
    write_failed(path_, "preparing /" + std::string(name));
  const hid_t d = H5Dcreate2(file_, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, pl, H5P_DEFAULT);
  const H5Closer d_closer(d, H5Dclose);
  if (d < 0) write_failed(path_, "creating /" + std::string(name));
}

void BeliefFile::write_row(const char* name, int rank, const double* v) {
  const hid_t d = H5Dopen2(file_, name, H5P_DEFAULT);
  const H5Closer d_closer(d, H5Dclose);
  if (d < 0) write_failed(path_, "opening /" + std::string(name));
  const hsize_t n[2] = {rows_ + 1, static_cast<hsize_t>(n_)};
  if (H5Dset_extent(d, n) < 0) write_failed(path_, "extending /" + std::string(name));
  const hid_t fs = H5Dget_space(d);
  const H5Closer fs_closer(fs, H5Sclose);
  const hsize_t start[2] = {rows_, 0}, count[2] = {1, static_cast<hsize_t>(n_)};
  if (fs < 0 || H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr) < 0)
    write_failed(path_, "selecting row " + std::to_string(rows_) + " of /" + std::string(name));
  const hid_t ms = H5Screate_simple(rank, count, nullptr);
  const H5Closer ms_closer(ms, H5Sclose);
  if (ms < 0 || H5Dwrite(d, H5T_NATIVE_DOUBLE, ms, fs, H5P_DEFAULT, v) < 0)
    write_failed(path_, "writing row " + std::to_string(rows_) + " of /" + std::string(name));
}

}  // namespace fieldsense::runner
