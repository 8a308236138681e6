#pragma once
// The sRGB transfer functions (IEC 61966-2-1), the one definition used by the glTF texture decoder, FLIP's sRGB
// inputs, the image readers' decoding of 8- and 16-bit files and the tone-mapped pictures.
namespace rsmref {

// EOTF: encoded value in [0, 1] → linear. The piecewise curve, not the 2.2 power approximation.
double srgbToLinear(double encoded);

// Its inverse (the encoding, OETF⁻¹ of the EOTF): linear value, clamped to [0, 1] → encoded.
double linearToSrgb(double linear);

}  // namespace rsmref
