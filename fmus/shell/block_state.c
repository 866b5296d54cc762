/* A block's state, copied by the shell: the groups its declaration names (fmus/layout.py, in
 * the order of the Python block's get_state), each from and to where the block says it lives
 * (state_slot); or the block's own callbacks (the Python block's JSON). */
#include "wc_block.h"

#include <string.h>

size_t wc_block_state_size(const wc_block *b)
{
    if (b->type->state_size) return b->type->state_size(b);
    size_t n = 0;
    for (int g = 0; g < b->n_groups; g++) n += (size_t)b->group_size[g];
    return n * sizeof(double);
}

/* through the bytes of buf: the shell's buffer need not be aligned for doubles */
void wc_block_get_state(const wc_block *b, void *buf)
{
    if (b->type->state_size) {
        b->type->get_state(b, buf);
        return;
    }
    if (b->type->settle) b->type->settle((wc_block *)b);   /* the same state, as declared */
    char *out = buf;
    for (int g = 0; g < b->n_groups; g++) {
        size_t bytes = sizeof(double) * (size_t)b->group_size[g];
        memcpy(out, b->type->state_slot((wc_block *)b, g), bytes);
        out += bytes;
    }
}

int wc_block_set_state(wc_block *b, const void *buf, wc_error *err)
{
    if (b->type->state_size) return b->type->set_state(b, buf, err);
    const char *in = buf;
    for (int g = 0; g < b->n_groups; g++) {
        size_t bytes = sizeof(double) * (size_t)b->group_size[g];
        memcpy(b->type->state_slot(b, g), in, bytes);
        in += bytes;
    }
    if (b->type->take && b->type->take(b, err)) return -1;
    if (b->type->restored) b->type->restored(b);
    return 0;
}
