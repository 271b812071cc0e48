// Declares the DICH algorithm parameters on stage/resource specs (so `dichflow inspect` shows them all, with
// the thesis' Table 5.1 defaults) and reads them back into the plain parameter structs.
#pragma once

#include <dichflow/stage.hpp>

#include "dich/params.hpp"

namespace dich::stages {

void declare_difference(dichflow::ParamDeclarations& d);
std::vector<std::string> difference_param_names();  // the names declare_difference() declares
dich::DifferenceParams read_difference(const dichflow::Config& c);

// The repeat's relative contrast match (dich.difference_image only, never the teach memory: it is not a
// difference parameter the two must agree on), with the stage's `preset` (thesis: off).
void declare_contrast_match(dichflow::ParamDeclarations& d);
dich::ContrastMatchParams read_contrast_match(const dichflow::Config& c);

void declare_aroi(dichflow::ParamDeclarations& d);
dich::AroiParams read_aroi(const dichflow::Config& c);

void declare_pairing(dichflow::ParamDeclarations& d);  // similarity + pairing + global search
void read_pairing(const dichflow::Config& c, dich::SimilarityParams& s, dich::PairingParams& p);

void declare_shift(dichflow::ParamDeclarations& d);
dich::ShiftParams read_shift(const dichflow::Config& c);

}  // namespace dich::stages
