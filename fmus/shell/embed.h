/* The embedded interpreter of wavecosim's FMI shell (embed.c): see there. */
#ifndef WAVECOSIM_EMBED_H
#define WAVECOSIM_EMBED_H

#include <stddef.h>

/* Start an embedded Python from the libpython `lib` (a dlopen handle, or RTLD_DEFAULT when the
 * host process has it loaded) whose file is `lib_path`. Returns NULL once it runs, else a
 * message (written to `message`) saying why not; nothing else happens to the process. What is
 * ignored of the environment is passed, one message a call, to `warn(env, text)`. */
const char *wavecosim_embed(void *lib, const char *lib_path, char *message, size_t size,
                            void (*warn)(void *env, const char *text), void *env);

#endif
