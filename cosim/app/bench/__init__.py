"""The benchmark (`wavecosim bench`): this master against libcosim, fmpy.ssp, the raw FMI calls
and a plain C master (`bench_floor`, `c_cosim.c`), and the sweep stage."""
