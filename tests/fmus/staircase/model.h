/* Event test model (a staircase): counters stepped by time events and by state events,
   and a discrete input integrated by a state.
     n:  time-event counter, n = floor(t / period)          (time events at k * period)
     m:  state-event counter, m = number of levels x crosses, levels level0 + k (x' = 1)
     w:  w' = u, u a discrete input: w(t) = integral of the held input
   The value at an event instant is the value after the event (FMI: right-continuous). */
#ifndef MODEL_H
#define MODEL_H

#define MODEL_IDENTIFIER_STRING "Staircase"
#define MODEL_GUID "{5d1a7c2e-3f4b-4e8a-9c61-2b7d0e9f4a13}"
#define MODEL_N_REALS 11
#define MODEL_N_STATES 2
#define MODEL_N_EVENT_INDICATORS 1
#define MODEL_VR_TIME 8
#define MODEL_CS_MAX_STEP 1e-3
#define MODEL_HAS_TIME_EVENTS 1

enum {
    VR_X = 0, VR_DER_X = 1, VR_N = 2, VR_M = 3, VR_PERIOD = 4, VR_LEVEL0 = 5,
    VR_U = 6, VR_W = 7, VR_DER_W = 9, VR_U_SEEN = 10
};

#endif
