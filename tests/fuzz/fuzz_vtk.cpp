// The VTK XML importer: the first byte picks what the input is — a piece
// (.vtu) listed by a fixed collection, or a collection (.pvd) beside a fixed
// valid piece; the rest is that file.
#include "fieldsense/error.h"
#include "fieldsense/runner/process/vtk_import.h"
#include "fuzz_input.h"

namespace {

const char kCollection[] = R"(<?xml version="1.0"?>
<VTKFile type="Collection" version="0.1">
  <Collection>
    <DataSet timestep="0" file="a.vtu"/>
    <DataSet timestep="0.5" file="b.vtu"/>
  </Collection>
</VTKFile>
)";

const char kPiece[] = R"(<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">
  <UnstructuredGrid>
    <Piece NumberOfPoints="2" NumberOfCells="1">
      <Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 0.001 0 0</DataArray></Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii">0 1</DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii">2</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">3</DataArray>
      </Cells>
      <PointData><DataArray type="Float64" Name="temperature" format="ascii">300 400</DataArray></PointData>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
)";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using fieldsense::fuzz::write_input;
  if (size < 1) return 0;
  const auto* piece = reinterpret_cast<const uint8_t*>(kPiece);
  const auto* collection = reinterpret_cast<const uint8_t*>(kCollection);
  std::string pvd;
  if (data[0] % 2 == 0) {  // the input is a piece
    pvd = write_input("series.pvd", collection, sizeof kCollection - 1);
    write_input("a.vtu", data + 1, size - 1);
    write_input("b.vtu", piece, sizeof kPiece - 1);
  } else {  // the input is the collection
    pvd = write_input("series.pvd", data + 1, size - 1);
    write_input("a.vtu", piece, sizeof kPiece - 1);
    write_input("b.vtu", piece, sizeof kPiece - 1);
  }
  try {
    (void)fieldsense::runner::process::import_vtk_series(pvd, (fieldsense::fuzz::scratch_dir() / "table.h5").string());
  } catch (const fieldsense::Error&) {
  }
  return 0;
}
