// Both heat models and their interface.
#pragma once

#include "fieldsense/model/deposition_heat_model.h"
#include "fieldsense/model/mesh_heat_model.h"
#include "fieldsense/model/process_model.h"
