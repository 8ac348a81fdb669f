// Every filter kind at once: the belief interface, the sparse information
// filter, the exact dense Kalman filter, the localized ensemble filter, and
// the statistics and patterns they use. Include the single headers to
// depend on less.
#pragma once

#include "fieldsense/filter/belief.h"
#include "fieldsense/filter/dense_kalman_filter.h"
#include "fieldsense/filter/ensemble_kalman_filter.h"
#include "fieldsense/filter/information_filter.h"
#include "fieldsense/filter/low_rank_filter.h"
#include "fieldsense/filter/ring_pattern.h"
#include "fieldsense/filter/statistics.h"
