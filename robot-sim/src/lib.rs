//! A simulated 7-DOF backdrivable arm (Barrett WAM), a simulated human
//! partner, a bottle, and scripted demonstrators that record the
//! demonstrations of the paper's two experiments (Rozo et al. 2016, section 4).
