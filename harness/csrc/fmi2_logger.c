/*
 * The FMI 2.0 logger callback of settle's native FMU host.
 *
 * fmi2CallbackLogger is variadic (its message is a printf format with
 * arguments), which stable Rust can call but not define. This shim is the
 * callback: it formats the message with vsnprintf and hands the text to the
 * Rust sink that the component environment names.
 */
#include <stdarg.h>
#include <stdio.h>

/* What the Rust side passes as fmi2ComponentEnvironment. */
typedef struct {
    void (*sink)(void *data, int status, const char *category, const char *message);
    void *data;
} settle_log_env;

/* Longest message kept; longer ones are cut. */
#define SETTLE_LOG_MAX 4096

void settle_fmi2_logger(void *env, const char *instance, int status, const char *category,
                        const char *format, ...) {
    settle_log_env *log = env;
    char message[SETTLE_LOG_MAX];
    va_list args;
    (void)instance;
    if (log == NULL || log->sink == NULL) {
        return;
    }
    if (format == NULL) {
        message[0] = '\0';
    } else {
        va_start(args, format);
        vsnprintf(message, sizeof message, format, args);
        va_end(args);
    }
    log->sink(log->data, status, category, message);
}
