//! HMM, HSMM and ADHSMM (Rozo et al. 2016, section 3.1; SPEC sections 1-3):
//! emissions, the forward variable of eq. (2)-(3) computed online, and
//! learning from demonstrations.
