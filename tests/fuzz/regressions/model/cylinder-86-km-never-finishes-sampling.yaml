# Soda can: xis (semymtr diameter x 0.w122 m
cylinder:
  radius: 86033
  height: 7.