#include "camera.h"

#include <math.h>

void drt_camera_init(const struct drt_scene *s, struct drt_camera *c)
{
    const struct drt_camera_desc *cd = &s->camera;
    c->world_from_camera = cd->world_from_camera;
    c->moving = cd->world_from_camera.animated &&
                !drt_xform_equal(&cd->world_from_camera.x[0], &cd->world_from_camera.x[1]);
    c->world_from_camera_open = drt_anim_xform_at(&cd->world_from_camera, cd->shutteropen);
    c->xres = s->film.xres;
    c->yres = s->film.yres;
    float aspect = cd->frameaspectratio > 0 ? cd->frameaspectratio : (float)c->xres / (float)c->yres;
    if (cd->has_screenwindow) {
        for (int i = 0; i < 4; i++)
            c->screen[i] = cd->screenwindow[i];
    } else if (aspect > 1) {
        /* pbrt: the shorter axis spans [-1, 1], so fov is that axis' angle */
        c->screen[0] = -aspect; c->screen[1] = aspect; c->screen[2] = -1; c->screen[3] = 1;
    } else {
        c->screen[0] = -1; c->screen[1] = 1; c->screen[2] = -1 / aspect; c->screen[3] = 1 / aspect;
    }
    c->tan_half = tanf(cd->fov * DRT_PI / 360.0f);
    c->lensradius = cd->lensradius;
    c->focaldistance = cd->focaldistance;
    c->shutter_open = cd->shutteropen;
    c->shutter_close = cd->shutterclose;
}

void drt_camera_ray(const struct drt_camera *c, const struct drt_camera_sample *cs, struct drt_ray *r)
{
    /* Raster to screen to a point on the z = 1 plane of camera space
     * (pbrt: raster y grows downward, screen y upward). */
    float sx = c->screen[0] + cs->p_film.x / (float)c->xres * (c->screen[1] - c->screen[0]);
    float sy = c->screen[3] - cs->p_film.y / (float)c->yres * (c->screen[3] - c->screen[2]);
    drt_vec3 d = drt_v3(sx * c->tan_half, sy * c->tan_half, 1);
    drt_vec3 o = drt_v3(0, 0, 0);

    /* Modify ray for depth of field: all rays through a pixel meet on the
     * plane of focus z = focaldistance. */
    if (c->lensradius > 0 && (cs->p_lens.x != 0 || cs->p_lens.y != 0)) {
        drt_vec3 p_focus = drt_mul(d, c->focaldistance); /* d.z == 1 */
        o = drt_v3(c->lensradius * cs->p_lens.x, c->lensradius * cs->p_lens.y, 0);
        d = drt_sub(p_focus, o);
    }
    d = drt_normalize(d);

    struct drt_xform moved;
    const struct drt_xform *x = &c->world_from_camera_open;
    if (c->moving) {
        moved = drt_anim_xform_at(&c->world_from_camera, cs->time);
        x = &moved;
    }
    r->o = drt_xform_point(x, o);
    r->d = drt_normalize(drt_xform_vector(x, d));
    r->tmin = 0;
    r->tmax = INFINITY;
    r->time = cs->time;
}
