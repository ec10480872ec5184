/* color.h: every colour conversion in drt, through OpenColorIO.
 *
 * The C++ lives in core/color.cpp; this header uses C types only.
 * drt renders in scene-linear Rec.709 (the config's scene_linear role).  A
 * struct drt_color holds one cached CPU processor from scene_linear to a
 * display and view of a config:
 *   - config_path if not NULL, else $OCIO if set and not empty, else the
 *     config shipped with drt (core/ocio/config.ocio, compiled in), which
 *     has a linear Rec.709 space and an sRGB display with views "Standard"
 *     (the sRGB transfer) and "Raw";
 *   - display and view NULL mean the config's defaults.
 * A studio config (ACES) works unchanged: drt asks only for its roles,
 * displays and views. */
#ifndef DRT_CORE_COLOR_H
#define DRT_CORE_COLOR_H

#include <stddef.h>

#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

struct drt_color;

/* Build the processor.  Errors (unreadable config, unknown display or view)
 * return DRT_ERR_COLOR with d naming the config and what OpenColorIO said. */
drt_status drt_color_create(const char *config_path, const char *display, const char *view,
                            struct drt_color **out, struct drt_diag *d);
void drt_color_destroy(struct drt_color *c); /* accepts NULL */

/* Convert npixels pixels of nch (3 or 4; alpha untouched) interleaved floats
 * in place from scene-linear to display-referred values.  Thread-safe. */
drt_status drt_color_apply(const struct drt_color *c, float *pixels, size_t npixels, int nch,
                           struct drt_diag *d);

/* Decode npixels pixels of nch (1 to 4; a 2nd or 4th channel, alpha, is
 * untouched) interleaved floats in place from an image encoding to linear
 * values: "sRGB" (IEC 61966-2-1: the linear toe below 0.04045, then
 * ((v + 0.055) / 1.055)^2.4), "gamma G" (v^G) or "linear" (nothing), for
 * the 8- and 16-bit images of imagemap textures.  Unknown encodings are
 * DRT_ERR_COLOR. */
drt_status drt_color_decode(float *pixels, size_t npixels, int nch, const char *encoding, struct drt_diag *d);

/* Names actually used, for metadata and `drt info`: the config's
 * description or path, the display, the view. Borrowed; live as long as c. */
const char *drt_color_config_name(const struct drt_color *c);
const char *drt_color_display(const struct drt_color *c);
const char *drt_color_view(const struct drt_color *c);

/* OpenColorIO's version string, "2.1.2". */
const char *drt_color_version(void);

#ifdef __cplusplus
}
#endif
#endif
