/* Generated from the blocks' declarations (fmus/layout.py, the LAYOUT of each block
 * class in fmus/blocks.py and fmus/network_block.py) by `python -m
 * wavecosim.fmus.cbuild`: do not edit. tests/fmus/test_layout.py fails when this
 * file and the declarations disagree on any slot. */
#ifndef WC_LAYOUT_H
#define WC_LAYOUT_H

/* the structure a block is built for (fmus/layout.py Shape) */
typedef struct {
    int n, n1, n2, w, N, P, m, p;
} wc_shape;

/* plant */
#define WC_PLANT_IN_TAU(s) 0
#define WC_PLANT_IN_F_EXT(s) ((s)->n)
#define WC_PLANT_N_IN(s) ((s)->n + (s)->m)
#define WC_PLANT_OUT_Q(s) 0
#define WC_PLANT_OUT_QD(s) ((s)->n)
#define WC_PLANT_OUT_POSE(s) (2 * (s)->n)
#define WC_PLANT_OUT_TWIST(s) (2 * (s)->n + (s)->p)
#define WC_PLANT_OUT_F_ENV(s) (2 * (s)->n + (s)->p + (s)->m)
#define WC_PLANT_N_OUT(s) (2 * (s)->n + (s)->p + 2 * (s)->m)
#define WC_PLANT_ST_Q(s) 0
#define WC_PLANT_ST_QD(s) ((s)->n)
#define WC_PLANT_ST_TAU(s) (2 * (s)->n)
#define WC_PLANT_ST_F_EXT(s) (3 * (s)->n)
#define WC_PLANT_N_ST(s) (3 * (s)->n + (s)->m)
/* plant state: its groups, in order, their sizes and which hold integers */
enum { WC_PLANT_S_Q, WC_PLANT_S_QD, WC_PLANT_S_TAU, WC_PLANT_S_F_EXT, WC_PLANT_S_COUNT };
static inline int wc_plant_state_sizes(const wc_shape *s, int *size,
                                       unsigned char *integer)
{
    (void)s;
    size[WC_PLANT_S_Q] = ((s)->n);
    size[WC_PLANT_S_QD] = ((s)->n);
    size[WC_PLANT_S_TAU] = ((s)->n);
    size[WC_PLANT_S_F_EXT] = ((s)->m);
    static const unsigned char flags[] = {0, 0, 0, 0};
    for (int g = 0; g < WC_PLANT_S_COUNT; g++) integer[g] = flags[g];
    return WC_PLANT_S_COUNT;
}

/* c1 */
#define WC_C1_IN_Q(s) 0
#define WC_C1_IN_QD(s) ((s)->n1)
#define WC_C1_IN_V_V(s) (2 * (s)->n1)
#define WC_C1_N_IN(s) (2 * (s)->n1 + (s)->n2)
#define WC_C1_OUT_TAU(s) 0
#define WC_C1_OUT_U_V(s) ((s)->n1)
#define WC_C1_OUT_QV(s) ((s)->n1 + (s)->n2)
#define WC_C1_OUT_QV_DOT(s) ((s)->n1 + 2 * (s)->n2)
#define WC_C1_OUT_Q2BAR(s) ((s)->n1 + 3 * (s)->n2)
#define WC_C1_OUT_TAU_V2(s) ((s)->n1 + 4 * (s)->n2)
#define WC_C1_OUT_E_FIG(s) ((s)->n1 + 5 * (s)->n2)
#define WC_C1_OUT_E_CTRL(s) ((s)->n1 + 5 * (s)->n2 + (s)->m)
#define WC_C1_OUT_P_PORT(s) ((s)->n1 + 5 * (s)->n2 + 2 * (s)->m)
#define WC_C1_N_OUT(s) ((s)->n1 + 5 * (s)->n2 + 2 * (s)->m + 1)
#define WC_C1_ST_QV(s) 0
#define WC_C1_ST_QV_DOT(s) ((s)->n2)
#define WC_C1_ST_Q2BAR(s) (2 * (s)->n2)
#define WC_C1_ST_TAU(s) (3 * (s)->n2)
#define WC_C1_ST_U_V(s) (3 * (s)->n2 + (s)->n1)
#define WC_C1_ST_QV_USED(s) (4 * (s)->n2 + (s)->n1)
#define WC_C1_ST_QV_DOT_USED(s) (5 * (s)->n2 + (s)->n1)
#define WC_C1_ST_TAU_V2(s) (6 * (s)->n2 + (s)->n1)
#define WC_C1_ST_E_FIG(s) (7 * (s)->n2 + (s)->n1)
#define WC_C1_ST_E_CTRL(s) (7 * (s)->n2 + (s)->n1 + (s)->m)
#define WC_C1_ST_POWER(s) (7 * (s)->n2 + (s)->n1 + 2 * (s)->m)
#define WC_C1_N_ST(s) (7 * (s)->n2 + (s)->n1 + 2 * (s)->m + 1)
/* c1 state: its groups, in order, their sizes and which hold integers */
enum { WC_C1_S_QV, WC_C1_S_QV_DOT, WC_C1_S_Q2BAR, WC_C1_S_TAU, WC_C1_S_U_V, WC_C1_S_QV_USED, WC_C1_S_QV_DOT_USED, WC_C1_S_TAU_V2, WC_C1_S_E_FIG, WC_C1_S_E_CTRL, WC_C1_S_POWER, WC_C1_S_COUNT };
static inline int wc_c1_state_sizes(const wc_shape *s, int *size,
                                    unsigned char *integer)
{
    (void)s;
    size[WC_C1_S_QV] = ((s)->n2);
    size[WC_C1_S_QV_DOT] = ((s)->n2);
    size[WC_C1_S_Q2BAR] = ((s)->n2);
    size[WC_C1_S_TAU] = ((s)->n1);
    size[WC_C1_S_U_V] = ((s)->n2);
    size[WC_C1_S_QV_USED] = ((s)->n2);
    size[WC_C1_S_QV_DOT_USED] = ((s)->n2);
    size[WC_C1_S_TAU_V2] = ((s)->n2);
    size[WC_C1_S_E_FIG] = ((s)->m);
    size[WC_C1_S_E_CTRL] = ((s)->m);
    size[WC_C1_S_POWER] = 1;
    static const unsigned char flags[] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    for (int g = 0; g < WC_C1_S_COUNT; g++) integer[g] = flags[g];
    return WC_C1_S_COUNT;
}

/* c2 */
#define WC_C2_IN_Q(s) 0
#define WC_C2_IN_QD(s) ((s)->n2)
#define WC_C2_IN_U_2(s) (2 * (s)->n2)
#define WC_C2_N_IN(s) (3 * (s)->n2)
#define WC_C2_OUT_TAU(s) 0
#define WC_C2_OUT_V_2(s) ((s)->n2)
#define WC_C2_OUT_Q2D(s) (2 * (s)->n2)
#define WC_C2_OUT_Q2D_DOT(s) (3 * (s)->n2)
#define WC_C2_OUT_P_PORT(s) (4 * (s)->n2)
#define WC_C2_N_OUT(s) (4 * (s)->n2 + 1)
#define WC_C2_ST_Q2D(s) 0
#define WC_C2_ST_Q2D_USED(s) ((s)->n2)
#define WC_C2_ST_Q2D_DOT(s) (2 * (s)->n2)
#define WC_C2_ST_TAU(s) (3 * (s)->n2)
#define WC_C2_ST_V_2(s) (4 * (s)->n2)
#define WC_C2_ST_POWER(s) (5 * (s)->n2)
#define WC_C2_N_ST(s) (5 * (s)->n2 + 1)
/* c2 state: its groups, in order, their sizes and which hold integers */
enum { WC_C2_S_Q2D, WC_C2_S_Q2D_USED, WC_C2_S_Q2D_DOT, WC_C2_S_TAU, WC_C2_S_V_2, WC_C2_S_POWER, WC_C2_S_COUNT };
static inline int wc_c2_state_sizes(const wc_shape *s, int *size,
                                    unsigned char *integer)
{
    (void)s;
    size[WC_C2_S_Q2D] = ((s)->n2);
    size[WC_C2_S_Q2D_USED] = ((s)->n2);
    size[WC_C2_S_Q2D_DOT] = ((s)->n2);
    size[WC_C2_S_TAU] = ((s)->n2);
    size[WC_C2_S_V_2] = ((s)->n2);
    size[WC_C2_S_POWER] = 1;
    static const unsigned char flags[] = {0, 0, 0, 0, 0, 0};
    for (int g = 0; g < WC_C2_S_COUNT; g++) integer[g] = flags[g];
    return WC_C2_S_COUNT;
}

/* wave_port */
#define WC_WAVE_PORT_IN_U_2(s) 0
#define WC_WAVE_PORT_IN_TAU(s) ((s)->n2)
#define WC_WAVE_PORT_N_IN(s) (2 * (s)->n2)
#define WC_WAVE_PORT_OUT_V_2(s) 0
#define WC_WAVE_PORT_OUT_Q_REF(s) ((s)->n2)
#define WC_WAVE_PORT_OUT_QD_REF(s) (2 * (s)->n2)
#define WC_WAVE_PORT_OUT_P_PORT(s) (3 * (s)->n2)
#define WC_WAVE_PORT_N_OUT(s) (3 * (s)->n2 + 1)
#define WC_WAVE_PORT_ST_Q2D(s) 0
#define WC_WAVE_PORT_ST_Q_REF(s) ((s)->n2)
#define WC_WAVE_PORT_ST_QD_REF(s) (2 * (s)->n2)
#define WC_WAVE_PORT_ST_V_2(s) (3 * (s)->n2)
#define WC_WAVE_PORT_ST_POWER(s) (4 * (s)->n2)
#define WC_WAVE_PORT_N_ST(s) (4 * (s)->n2 + 1)
/* wave_port state: its groups, in order, their sizes and which hold integers */
enum { WC_WAVE_PORT_S_Q2D, WC_WAVE_PORT_S_Q_REF, WC_WAVE_PORT_S_QD_REF, WC_WAVE_PORT_S_V_2, WC_WAVE_PORT_S_POWER, WC_WAVE_PORT_S_COUNT };
static inline int wc_wave_port_state_sizes(const wc_shape *s, int *size,
                                           unsigned char *integer)
{
    (void)s;
    size[WC_WAVE_PORT_S_Q2D] = ((s)->n2);
    size[WC_WAVE_PORT_S_Q_REF] = ((s)->n2);
    size[WC_WAVE_PORT_S_QD_REF] = ((s)->n2);
    size[WC_WAVE_PORT_S_V_2] = ((s)->n2);
    size[WC_WAVE_PORT_S_POWER] = 1;
    static const unsigned char flags[] = {0, 0, 0, 0, 0};
    for (int g = 0; g < WC_WAVE_PORT_S_COUNT; g++) integer[g] = flags[g];
    return WC_WAVE_PORT_S_COUNT;
}

/* reference */
#define WC_REFERENCE_IN_Q(s) 0
#define WC_REFERENCE_IN_QD(s) ((s)->n)
#define WC_REFERENCE_N_IN(s) (2 * (s)->n)
#define WC_REFERENCE_OUT_TAU(s) 0
#define WC_REFERENCE_N_OUT(s) ((s)->n)
#define WC_REFERENCE_ST_TAU(s) 0
#define WC_REFERENCE_N_ST(s) ((s)->n)
/* reference state: its groups, in order, their sizes and which hold integers */
enum { WC_REFERENCE_S_TAU, WC_REFERENCE_S_COUNT };
static inline int wc_reference_state_sizes(const wc_shape *s, int *size,
                                           unsigned char *integer)
{
    (void)s;
    size[WC_REFERENCE_S_TAU] = ((s)->n);
    static const unsigned char flags[] = {0};
    for (int g = 0; g < WC_REFERENCE_S_COUNT; g++) integer[g] = flags[g];
    return WC_REFERENCE_S_COUNT;
}

/* delay */
#define WC_DELAY_IN_U(s) 0
#define WC_DELAY_N_IN(s) ((s)->w)
#define WC_DELAY_OUT_Y(s) 0
#define WC_DELAY_N_OUT(s) ((s)->w)
#define WC_DELAY_ST_LINE(s) 0
#define WC_DELAY_ST_Y(s) ((s)->N * (s)->w)
#define WC_DELAY_ST_U(s) ((s)->N * (s)->w + (s)->w)
#define WC_DELAY_N_ST(s) ((s)->N * (s)->w + 2 * (s)->w)
/* delay state: its groups, in order, their sizes and which hold integers */
enum { WC_DELAY_S_LINE, WC_DELAY_S_Y, WC_DELAY_S_U, WC_DELAY_S_COUNT };
static inline int wc_delay_state_sizes(const wc_shape *s, int *size,
                                       unsigned char *integer)
{
    (void)s;
    size[WC_DELAY_S_LINE] = ((s)->N * (s)->w);
    size[WC_DELAY_S_Y] = ((s)->w);
    size[WC_DELAY_S_U] = ((s)->w);
    static const unsigned char flags[] = {0, 0, 0};
    for (int g = 0; g < WC_DELAY_S_COUNT; g++) integer[g] = flags[g];
    return WC_DELAY_S_COUNT;
}

/* environment */
#define WC_ENVIRONMENT_IN_POSE(s) 0
#define WC_ENVIRONMENT_IN_TWIST(s) ((s)->p)
#define WC_ENVIRONMENT_N_IN(s) ((s)->p + (s)->m)
#define WC_ENVIRONMENT_OUT_F_EXT(s) 0
#define WC_ENVIRONMENT_N_OUT(s) ((s)->m)
#define WC_ENVIRONMENT_ST_POSE(s) 0
#define WC_ENVIRONMENT_ST_TWIST(s) ((s)->p)
#define WC_ENVIRONMENT_N_ST(s) ((s)->p + (s)->m)
/* environment state: its groups, in order, their sizes and which hold integers */
enum { WC_ENVIRONMENT_S_POSE, WC_ENVIRONMENT_S_TWIST, WC_ENVIRONMENT_S_COUNT };
static inline int wc_environment_state_sizes(const wc_shape *s, int *size,
                                             unsigned char *integer)
{
    (void)s;
    size[WC_ENVIRONMENT_S_POSE] = ((s)->p);
    size[WC_ENVIRONMENT_S_TWIST] = ((s)->m);
    static const unsigned char flags[] = {0, 0};
    for (int g = 0; g < WC_ENVIRONMENT_S_COUNT; g++) integer[g] = flags[g];
    return WC_ENVIRONMENT_S_COUNT;
}

/* network */
#define WC_NETWORK_IN_U(s) 0
#define WC_NETWORK_N_IN(s) ((s)->w)
#define WC_NETWORK_OUT_Y(s) 0
#define WC_NETWORK_OUT_E_SENT(s) ((s)->w)
#define WC_NETWORK_OUT_E_RECEIVED(s) ((s)->w + 1)
#define WC_NETWORK_OUT_E_REMOVED(s) ((s)->w + 2)
#define WC_NETWORK_OUT_E_GENERATED(s) ((s)->w + 3)
#define WC_NETWORK_OUT_N_LOST(s) ((s)->w + 4)
#define WC_NETWORK_N_OUT(s) ((s)->w + 5)
#define WC_NETWORK_ST_CLOCK(s) 0
#define WC_NETWORK_ST_ENERGIES(s) 5
#define WC_NETWORK_ST_COUNTERS(s) 11
#define WC_NETWORK_ST_LAST_VALUE(s) 17
#define WC_NETWORK_ST_IN_FLIGHT(s) (17 + (s)->w)
#define WC_NETWORK_ST_ARRIVAL(s) (18 + (s)->w)
#define WC_NETWORK_ST_INDEX(s) (18 + (s)->w + (s)->P)
#define WC_NETWORK_ST_ENERGY(s) (18 + (s)->w + 2 * (s)->P)
#define WC_NETWORK_ST_WAVE(s) (18 + (s)->w + 3 * (s)->P)
#define WC_NETWORK_ST_Y(s) (18 + (s)->w + 3 * (s)->P + (s)->P * (s)->w)
#define WC_NETWORK_ST_U(s) (18 + 2 * (s)->w + 3 * (s)->P + (s)->P * (s)->w)
#define WC_NETWORK_N_ST(s) (18 + 3 * (s)->w + 3 * (s)->P + (s)->P * (s)->w)
/* network state: its groups, in order, their sizes and which hold integers */
enum { WC_NETWORK_S_CLOCK, WC_NETWORK_S_ENERGIES, WC_NETWORK_S_COUNTERS, WC_NETWORK_S_LAST_VALUE, WC_NETWORK_S_IN_FLIGHT, WC_NETWORK_S_ARRIVAL, WC_NETWORK_S_INDEX, WC_NETWORK_S_ENERGY, WC_NETWORK_S_WAVE, WC_NETWORK_S_Y, WC_NETWORK_S_U, WC_NETWORK_S_COUNT };
static inline int wc_network_state_sizes(const wc_shape *s, int *size,
                                         unsigned char *integer)
{
    (void)s;
    size[WC_NETWORK_S_CLOCK] = 5;
    size[WC_NETWORK_S_ENERGIES] = 6;
    size[WC_NETWORK_S_COUNTERS] = 6;
    size[WC_NETWORK_S_LAST_VALUE] = ((s)->w);
    size[WC_NETWORK_S_IN_FLIGHT] = 1;
    size[WC_NETWORK_S_ARRIVAL] = ((s)->P);
    size[WC_NETWORK_S_INDEX] = ((s)->P);
    size[WC_NETWORK_S_ENERGY] = ((s)->P);
    size[WC_NETWORK_S_WAVE] = ((s)->P * (s)->w);
    size[WC_NETWORK_S_Y] = ((s)->w);
    size[WC_NETWORK_S_U] = ((s)->w);
    static const unsigned char flags[] = {1, 0, 1, 0, 1, 1, 1, 0, 0, 0, 0};
    for (int g = 0; g < WC_NETWORK_S_COUNT; g++) integer[g] = flags[g];
    return WC_NETWORK_S_COUNT;
}

#endif
