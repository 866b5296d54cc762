/* What the test hosts c_host.c and c_cosim.c share: status names and the FMU logger, which
 * writes "[status] instance: category: message" to stderr (c_host: "[status] category:
 * message", HOST_LOG_INSTANCE 0). */
#ifndef HOST_LOG_H
#define HOST_LOG_H

#include <stdarg.h>
#include <stdio.h>

#include "fmi2_types.h"

#ifndef HOST_LOG_INSTANCE
#define HOST_LOG_INSTANCE 1
#endif

static const char *status_name(fmi2Status s) {
    static const char *const names[] = {"fmi2OK", "fmi2Warning", "fmi2Discard",
                                        "fmi2Error", "fmi2Fatal", "fmi2Pending"};
    return (unsigned)s < sizeof names / sizeof *names ? names[s] : "unknown";
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s] ", status_name(status));
    if (HOST_LOG_INSTANCE) fprintf(stderr, "%s: ", instance ? instance : "");
    fprintf(stderr, "%s: ", category ? category : "");
    vfprintf(stderr, message ? message : "", args);   /* the FMU's message is a format */
    fputc('\n', stderr);
    va_end(args);
}

#endif
