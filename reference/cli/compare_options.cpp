#include "reference/cli/compare_options.h"

#include "common/analysis/error_maps.h"
#include "common/analysis/flip.h"

namespace rsmref::cli {

CLI::Option* addComparisonOptions(CLI::App& cmd, analysis::CompareOptions& o, ComparisonFlags& flags) {
  cmd.add_option("--channels", o.channels,
                 "channels compared: auto (E_ind, else the image's R,G,B or first RGB layer, else its one grey "
                 "channel; each image its own), a base name (E_ind, L_ind, final: its .R/.G/.B) or a "
                 "comma-separated list of channel names (R,G,B or X.R,X.G,X.B is a colour triplet)")
      ->capture_default_str();
  CLI::Option* mask = cmd.add_option("--mask-channel", o.maskChannel,
                                     "validity mask channel (a pixel counts where both images' masks are 1 or a mask "
                                     "is absent; \"\" = all pixels)")
                          ->capture_default_str();
  cmd.add_option("--threshold", o.shadowThreshold,
                 "indirect-shadow threshold on the reference's V_ind = E_ind / E_ind_novis (luminance)")
      ->capture_default_str();
  cmd.add_option("--ppd", o.pixelsPerDegree, "FLIP pixels per degree of visual angle")->capture_default_str();
  cmd.add_option("--flip", flags.flip,
                 "FLIP variant: auto (ldr when both inputs are 8/16-bit integer images, else hdr), hdr (linear "
                 "inputs), ldr (values in [0,1]) or off")
      ->capture_default_str();
  cmd.add_option("--map-range", flags.mapRange,
                 "top of the signed, absolute and relative error maps' colour bars: pNN (the NN-th percentile "
                 "of the valid pixels' magnitudes; larger values are drawn in the clip colour), max, or a "
                 "number in the image's units (the relative map then keeps p99); sweep: each run's report and "
                 "the summary's shared scale over every run")
      ->capture_default_str();
  return mask;
}

void applyComparisonFlags(const ComparisonFlags& flags, analysis::CompareOptions& o) {
  o.flip = analysis::parseFlipMode(flags.flip);
  o.mapRange = analysis::parseMapRange(flags.mapRange);
  analysis::requireValidPixelsPerDegree(o.pixelsPerDegree);
}

}  // namespace rsmref::cli
