/*
 * parameter_lists.c - the three list parameters fls_inputs, fls_centres and
 * fls_input_scaling, read as the slave reads them (SuspensionController.
 * controller_parameters: comma-separated items, blanks ignored, one centre list for every
 * input or one per input separated by ';', one scale for all inputs or one per input),
 * and checked with the rules of ControllerParameters.validate().
 */
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctl_internal.h"

static const char *const SIGNALS[] = {"x1", "x2", "x2dot", "S", "Sdot"};
#define COUNT(a) (sizeof(a) / sizeof((a)[0]))

static int is_blank(const char *begin, const char *end)
{
    for (; begin < end; ++begin)
        if (!isspace((unsigned char)*begin))
            return 0;
    return 1;
}

/* float() of the text [begin, end): decimal, inf, infinity, nan, with surrounding blanks. */
static int parse_float(const char *begin, const char *end, double *value)
{
    char buffer[CTL_TEXT_SIZE];
    char *stop;
    size_t i, n;
    while (begin < end && isspace((unsigned char)*begin)) ++begin;
    while (end > begin && isspace((unsigned char)end[-1])) --end;
    n = (size_t)(end - begin);
    if (n == 0 || n >= sizeof buffer)
        return -1;
    for (i = 0; i < n; ++i) /* strtod also reads hexadecimal and nan(...), float() not */
        if (strchr("xX(", begin[i]) != NULL)
            return -1;
    memcpy(buffer, begin, n);
    buffer[n] = '\0';
    *value = strtod(buffer, &stop);
    return *stop == '\0' ? 0 : -1;
}

/* The comma-separated numbers of [begin, end) (the slave's _floats); empty items are
 * skipped. Returns the count, or -1 if an item is not a number. */
static int parse_floats(const char *begin, const char *end, double *values, size_t room,
                        size_t *count)
{
    *count = 0;
    while (begin <= end) {
        const char *comma = memchr(begin, ',', (size_t)(end - begin));
        const char *item_end = comma ? comma : end;
        if (!is_blank(begin, item_end)) {
            double v;
            if (parse_float(begin, item_end, &v) != 0)
                return -1;
            if (*count < room)
                values[*count] = v;
            *count += 1;
        }
        if (!comma)
            break;
        begin = comma + 1;
    }
    return 0;
}

size_t ctl_parse_inputs(CtlProblems *pr, const char *text, CtlConfig *cfg)
{
    const char *allowed = "{x1, x2, x2dot, S, Sdot}";
    const char *begin = text;
    size_t n = 0, i, j;
    int unknown = 0, repeated = 0;
    char unknown_names[CTL_TEXT_SIZE + 8] = "";
    for (;;) {
        const char *comma = strchr(begin, ',');
        const char *end = comma ? comma : begin + strlen(begin);
        while (begin < end && isspace((unsigned char)*begin)) ++begin;
        while (end > begin && isspace((unsigned char)end[-1])) --end;
        if (end > begin) {
            int signal = -1;
            for (j = 0; j < COUNT(SIGNALS); ++j)
                if (strlen(SIGNALS[j]) == (size_t)(end - begin)
                    && strncmp(SIGNALS[j], begin, (size_t)(end - begin)) == 0)
                    signal = (int)j;
            if (signal < 0) {
                size_t used = strlen(unknown_names);
                snprintf(unknown_names + used, sizeof unknown_names - used, "%s'%.*s'",
                         unknown ? ", " : "", (int)(end - begin), begin);
                unknown = 1;
            }
            for (i = 0; i < n && i < CTL_MAX_INPUTS; ++i)
                if (signal >= 0 && cfg->signal[i] == signal)
                    repeated = 1;
            if (n < CTL_MAX_INPUTS)
                cfg->signal[n] = signal;
            ++n;
        }
        if (!comma)
            break;
        begin = comma + 1;
    }
    if (n == 0)
        ctl_problem(pr, "Parameter fls_inputs = '%s' is invalid: it must be a non-empty list of "
                "signal names from %s.", text, allowed);
    if (unknown)
        ctl_problem(pr, "Parameter fls_inputs = '%s' names unknown signals [%s]: allowed names "
                "are %s.", text, unknown_names, allowed);
    if (repeated)
        ctl_problem(pr, "Parameter fls_inputs = '%s' repeats a signal: each signal may feed the "
                "fuzzy basis once.", text);
    return n;
}

/* fls_centres: one list, or one per input separated by ';'. Returns the number of sets. */
size_t ctl_parse_centres(CtlProblems *pr, const char *text, size_t n_inputs, CtlConfig *cfg,
                            int *ok)
{
    const char *begin = text, *end_all = text + strlen(text);
    size_t sets = 0, total = 0, i;
    int finite = 1;
    *ok = 1;
    for (;;) {
        const char *semicolon = strchr(begin, ';');
        const char *end = semicolon ? semicolon : end_all;
        if (!is_blank(begin, end)) {
            size_t count;
            const size_t room = total < CTL_MAX_CENTRES ? CTL_MAX_CENTRES - total : 0;
            if (parse_floats(begin, end, cfg->centres + total, room, &count) != 0) {
                ctl_problem(pr, "Parameter fls_centres = '%.*s' is not a comma-separated list "
                        "of numbers.", (int)(end - begin), begin);
                *ok = 0;
            } else if (count == 0) {
                ctl_problem(pr, "Parameter fls_centres = '%.*s' is empty.", (int)(end - begin),
                        begin);
                *ok = 0;
            }
            if (sets < CTL_MAX_INPUTS)
                cfg->n_centres[sets] = count;
            total += count;
            ++sets;
        }
        if (!semicolon)
            break;
        begin = semicolon + 1;
    }
    if (!*ok)
        return 0;
    if (sets == 1 && n_inputs != 1) { /* one list for every input */
        const size_t m = cfg->n_centres[0];
        for (i = 1; i < n_inputs && i < CTL_MAX_INPUTS && (i + 1) * m <= CTL_MAX_CENTRES; ++i) {
            memcpy(cfg->centres + i * m, cfg->centres, m * sizeof(double));
            cfg->n_centres[i] = m;
        }
        sets = n_inputs;
        total = m * n_inputs;
    }
    if (total > CTL_MAX_CENTRES) {
        ctl_problem(pr, "Parameter fls_centres = '%s' has %lu centres in all: this C build takes "
                "at most %d.", text, (unsigned long)total, CTL_MAX_CENTRES);
        *ok = 0;
        return sets;
    }
    for (i = 0; i < total; ++i)
        if (!isfinite(cfg->centres[i]))
            finite = 0;
    if (sets == 0)
        ctl_problem(pr, "Parameter fls_centres = '%s' is mis-shaped: it must be a non-empty list "
                "with one non-empty list of centres per input.", text);
    if (!finite)
        ctl_problem(pr, "Parameter fls_centres = '%s' contains non-finite or non-numeric values: "
                "every centre must be a finite number.", text);
    if (sets != 0 && n_inputs != 0 && sets != n_inputs)
        ctl_problem(pr, "Parameter fls_centres = '%s' has %lu centre sets: it must have one per "
                "FLS input, i.e. %lu.", text, (unsigned long)sets, (unsigned long)n_inputs);
    *ok = sets != 0 && finite && (n_inputs == 0 || sets == n_inputs);
    return sets;
}

int ctl_parse_scaling(CtlProblems *pr, const char *text, size_t n_inputs, CtlConfig *cfg)
{
    double values[CTL_MAX_INPUTS + 1];
    size_t count, i;
    int ok = 1;
    if (parse_floats(text, text + strlen(text), values, COUNT(values), &count) != 0) {
        ctl_problem(pr, "Parameter fls_input_scaling = '%s' is not a comma-separated list of "
                "numbers.", text);
        return 0;
    }
    if (count == 0) {
        ctl_problem(pr, "Parameter fls_input_scaling = '%s' is empty.", text);
        return 0;
    }
    for (i = 0; i < count && i < COUNT(values); ++i)
        if (!(isfinite(values[i]) && values[i] > 0.0))
            ok = 0;
    if (!ok) {
        ctl_problem(pr, "Parameter fls_input_scaling = '%s' is invalid: it must be a list of "
                "finite numbers > 0.", text);
        return 0;
    }
    if (count == 1) { /* one value for every input */
        for (i = 0; i < CTL_MAX_INPUTS; ++i)
            cfg->scaling[i] = values[0];
        count = n_inputs;
    } else if (count <= CTL_MAX_INPUTS) {
        memcpy(cfg->scaling, values, count * sizeof(double));
    }
    if (n_inputs != 0 && count != n_inputs) {
        ctl_problem(pr, "Parameter fls_input_scaling = '%s' has %lu entries: it must have one per "
                "FLS input, i.e. %lu.", text, (unsigned long)count, (unsigned long)n_inputs);
        return 0;
    }
    return 1;
}

