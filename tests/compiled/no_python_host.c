/* A C co-simulation host with no Python anywhere in the process, for the compiled FMUs.
 *
 * It is cosim/app/bench/c_cosim.c (wavecosim's master semantics in plain C: instantiate, initialize,
 * step FMU by FMU with the delayed links of the spec, print the chosen outputs after every
 * step), whose main() runs first; then, with every FMU library still loaded (c_cosim frees the
 * instances but never unloads a library), this program reads /proc/self/maps and says how many
 * FMU libraries and how many libpython mappings the process holds, on stderr:
 *
 *   no_python_host: maps: 3 FMU libraries, 0 libpython
 *
 * Exit: c_cosim's code, or 3 if a libpython is mapped, 4 if no FMU library is.
 *
 * Build: gcc -O2 -Wall -Wextra -Werror -I fmus/native -I tests/fmus -o no_python_host
 *   tests/compiled/no_python_host.c -ldl
 */
#define main c_cosim_main
#include "c_cosim.c"
#undef main

int main(int argc, char **argv)
{
    int rc = c_cosim_main(argc, argv);
    FILE *maps = fopen("/proc/self/maps", "r");
    if (!maps) {
        perror("no_python_host: /proc/self/maps");
        return 5;
    }
    char line[4096];
    int fmus = 0, python = 0;
    while (fgets(line, sizeof line, maps)) {
        if (strstr(line, "libpython")) python++;
        if (strstr(line, "/binaries/linux64/Wavecosim") && strstr(line, " r-xp ")) fmus++;
    }
    fclose(maps);
    fprintf(stderr, "no_python_host: maps: %d FMU libraries, %d libpython\n", fmus, python);
    if (python) return 3;
    if (!fmus) return 4;
    return rc;
}
