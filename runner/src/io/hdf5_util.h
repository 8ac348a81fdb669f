// Small HDF5 helpers shared by the runner's files (ground-truth tables,
// run checkpoints): checked ids, scalar and 1-D datasets, string
// attributes. Every failure is an InputError naming the operation.
#pragma once

#include <hdf5.h>

#include <algorithm>
#include <string>
#include <vector>

#include "fieldsense/error.h"

namespace fieldsense::runner::h5 {

/// Closes an HDF5 handle when it leaves scope — on an exception too: a
/// handle left open keeps its file open, and the library's own shutdown at
/// exit then fails on it.
class H5Closer {
 public:
  H5Closer(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Closer() {
    if (id_ >= 0) close_(id_);
  }
  H5Closer(const H5Closer&) = delete;
  H5Closer& operator=(const H5Closer&) = delete;

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

/// Silences HDF5's own error stack while in scope (the exceptions thrown
/// say what failed, naming the file).
class QuietErrors {
 public:
  QuietErrors() {
    H5Eget_auto2(H5E_DEFAULT, &fn_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietErrors() { H5Eset_auto2(H5E_DEFAULT, fn_, data_); }
  QuietErrors(const QuietErrors&) = delete;
  QuietErrors& operator=(const QuietErrors&) = delete;

 private:
  H5E_auto2_t fn_ = nullptr;
  void* data_ = nullptr;
};

/// The name of the file that holds `obj` ("an HDF5 file" when unknown).
inline std::string file_of(hid_t obj) {
  const ssize_t n = obj >= 0 ? H5Fget_name(obj, nullptr, 0) : -1;
  if (n <= 0) return "an HDF5 file";
  std::string name(static_cast<size_t>(n) + 1, '\0');
  H5Fget_name(obj, name.data(), name.size());
  name.resize(static_cast<size_t>(n));
  return name;
}

/// Failures name the file of `loc` and the operation; a read that fails in
/// a file that opened is a damaged or truncated file, a write a full disk
/// or a file-size limit, most often.
inline void h5check(herr_t r, hid_t loc, const std::string& what) {
  if (r < 0) throw InputError(file_of(loc) + ": HDF5 " + what + " failed (a damaged or truncated file?)");
}
inline hid_t h5id(hid_t id, hid_t loc, const std::string& what) {
  if (id < 0) throw InputError(file_of(loc) + ": HDF5 " + what + " failed (a damaged or truncated file?)");
  return id;
}
inline void h5write_check(herr_t r, hid_t loc, const std::string& what) {
  if (r < 0) throw IoError(file_of(loc) + ": HDF5 " + what + " failed (a full disk or a file-size limit?)");
}

/// Creates (truncates) `path` in the HDF5 1.10 format, whose metadata
/// (superblock, object headers, chunk indexes) carries checksums: a damaged
/// file then fails to read, naming itself, instead of giving wrong numbers.
/// Returns a negative id on failure, as H5Fcreate does.
inline hid_t create_file(const std::string& path) {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  if (fapl < 0) return fapl;
  H5Pset_libver_bounds(fapl, H5F_LIBVER_V110, H5F_LIBVER_LATEST);
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  return f;
}

/// The dataset-creation properties of checked data: chunks of `chunk` and a
/// Fletcher-32 checksum per chunk (after any compression set before this
/// call), verified on every read.
inline herr_t set_checked_chunks(hid_t dcpl, int rank, const hsize_t* chunk) {
  const herr_t r = H5Pset_chunk(dcpl, rank, chunk);
  return r < 0 ? r : H5Pset_fletcher32(dcpl);
}

inline void attr_string(hid_t obj, const char* name, const std::string& value) {
  const hid_t t = h5id(H5Tcopy(H5T_C_S1), obj, std::string("a string type for attribute ") + name);
  const H5Closer t_closer(t, H5Tclose);
  H5Tset_size(t, std::max<size_t>(1, value.size()));
  H5Tset_cset(t, H5T_CSET_UTF8);
  const hid_t sp = h5id(H5Screate(H5S_SCALAR), obj, std::string("a dataspace for attribute ") + name);
  const H5Closer sp_closer(sp, H5Sclose);
  const hid_t a = h5id(H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT), obj, std::string("creating attribute ") + name);
  const H5Closer a_closer(a, H5Aclose);
  h5write_check(H5Awrite(a, t, value.empty() ? " " : value.c_str()), obj, std::string("writing attribute ") + name);
}

inline std::string read_attr_string(hid_t obj, const char* name) {
  if (H5Aexists(obj, name) <= 0) return "";
  const hid_t a = h5id(H5Aopen(obj, name, H5P_DEFAULT), obj, std::string("opening attribute ") + name);
  const H5Closer a_closer(a, H5Aclose);
  const hid_t t = h5id(H5Aget_type(a), obj, std::string("the type of attribute ") + name);
  const H5Closer t_closer(t, H5Tclose);
  const size_t n = H5Tget_size(t);
  std::string s(n, '\0');
  if (H5Tget_class(t) == H5T_STRING && !H5Tis_variable_str(t))
    h5check(H5Aread(a, t, s.data()), obj, std::string("reading attribute ") + name);
  while (!s.empty() && (s.back() == '\0' || s.back() == ' ')) s.pop_back();
  return s;
}

inline void attr_double(hid_t obj, const char* name, double v) {
  const hid_t sp = h5id(H5Screate(H5S_SCALAR), obj, std::string("a dataspace for attribute ") + name);
  const H5Closer sp_closer(sp, H5Sclose);
  const hid_t a = h5id(H5Acreate2(obj, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT), obj,
                       std::string("creating attribute ") + name);
  const H5Closer a_closer(a, H5Aclose);
  h5write_check(H5Awrite(a, H5T_NATIVE_DOUBLE, &v), obj, std::string("writing attribute ") + name);
}

template <typename T>
inline void write_1d(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, const std::vector<T>& v,
                     const char* units) {
  const hsize_t dims[1] = {v.size()};
  const hid_t sp = H5Screate_simple(1, dims, nullptr);
  const H5Closer sp_closer(sp, H5Sclose);
  const hid_t pl = H5Pcreate(H5P_DATASET_CREATE);
  const H5Closer pl_closer(pl, H5Pclose);
  const hsize_t chunk[1] = {std::min<hsize_t>(std::max<hsize_t>(1, v.size()), hsize_t{1} << 20)};
  if (!v.empty()) h5write_check(set_checked_chunks(pl, 1, chunk), loc, std::string("preparing /") + name);
  const hid_t d = h5id(H5Dcreate2(loc, name, file_type, sp, H5P_DEFAULT, pl, H5P_DEFAULT), loc,
                       std::string("creating dataset /") + name);
  const H5Closer d_closer(d, H5Dclose);
  if (!v.empty())
    h5write_check(H5Dwrite(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), loc, std::string("writing /") + name);
  if (units) attr_string(d, "units", units);
}

inline void write_scalar(hid_t loc, const char* name, double v) {
  const hid_t sp = h5id(H5Screate(H5S_SCALAR), loc, std::string("a dataspace for /") + name);
  const H5Closer sp_closer(sp, H5Sclose);
  const hid_t d = h5id(H5Lexists(loc, name, H5P_DEFAULT) > 0 ? H5Dopen2(loc, name, H5P_DEFAULT)
                                                              : H5Dcreate2(loc, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                       loc, std::string("creating dataset /") + name);
  const H5Closer d_closer(d, H5Dclose);
  h5write_check(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &v), loc, std::string("writing /") + name);
}

inline double read_scalar(hid_t loc, const char* name) {
  const hid_t d = h5id(H5Dopen2(loc, name, H5P_DEFAULT), loc, std::string("opening dataset /") + name);
  const H5Closer d_closer(d, H5Dclose);
  double v = 0;
  h5check(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &v), loc, std::string("reading /") + name);
  return v;
}

// Dataset extent along each dimension; throws naming the file and dataset.
inline std::vector<hsize_t> extent(hid_t file, const std::string& file_name, const char* name, int rank) {
  if (H5Lexists(file, name, H5P_DEFAULT) <= 0)
    throw InputError(file_name + ": dataset /" + std::string(name) + " is missing (docs/ground_truth.md)");
  const hid_t d = h5id(H5Dopen2(file, name, H5P_DEFAULT), file, std::string("opening dataset /") + name);
  const H5Closer d_closer(d, H5Dclose);
  const hid_t sp = h5id(H5Dget_space(d), file, std::string("reading the extent of /") + name);
  const H5Closer sp_closer(sp, H5Sclose);
  const int r = H5Sget_simple_extent_ndims(sp);
  if (r != rank)
    throw InputError(file_name + ": dataset /" + std::string(name) + " has rank " + std::to_string(r) +
                     ", expected " + std::to_string(rank));
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  H5Sget_simple_extent_dims(sp, dims.data(), nullptr);
  return dims;
}

template <typename T>
inline std::vector<T> read_all(hid_t file, const char* name, hid_t mem_type, size_t count) {
  std::vector<T> v(count);
  const hid_t d = h5id(H5Dopen2(file, name, H5P_DEFAULT), file, std::string("opening dataset /") + name);
  const H5Closer d_closer(d, H5Dclose);
  if (count) h5check(H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), file, std::string("reading /") + name);
  return v;
}

}  // namespace fieldsense::runner::h5
