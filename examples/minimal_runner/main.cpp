// Minimal external runner: proves that fieldsense::core can be found with
// find_package and linked from a project of one's own. It grows with the
// core (model + one predict/update once the filter exists).
#include <fieldsense/blas.h>
#include <fieldsense/version.h>

#include <iostream>

int main() {
  fieldsense::set_blas_threads(1);
  std::cout << "minimal_runner linked against fieldsense " << fieldsense::version() << " ("
            << fieldsense::git_commit() << ")\n"
            << "BLAS: " << fieldsense::describe(fieldsense::blas_info()) << "\n";
  return 0;
}
