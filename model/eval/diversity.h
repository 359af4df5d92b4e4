#pragma once
// Diversity (Action2Motion): the mean L2 distance between the features of random pairs.
#include <cstdint>

#include "model/eval/frechet.h"

namespace motion::eval {

// Mean L2 distance over `pairs` pairs (i, j), i != j, drawn uniformly with std::mt19937_64(seed).
// Throws InvalidArgument for fewer than 2 rows or pairs < 1.
double diversity(const FeatureSet& features, int pairs, uint64_t seed);

}  // namespace motion::eval
