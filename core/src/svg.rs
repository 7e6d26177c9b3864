//! Specimen pictures (`specimen.svg`): grains coloured by mineral, boundaries and cracks.
