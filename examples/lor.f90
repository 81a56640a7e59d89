!----------------------------------------------------------------------
! lor: the Lorenz equations as a Fortran user file (the same model as
! lor.c), r = PAR(1), sigma = PAR(2) = 10, b = PAR(3) = 8/3:
!   x' = sigma (y - x),  y' = r x - y - x z,  z' = x y - b z
! STPNT: the non-trivial equilibrium C+ = (sqrt(b (r-1)), sqrt(b (r-1)), r-1)
! at r = 2.
!----------------------------------------------------------------------

SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
  DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM,NDIM), DFDP(NDIM,*)

  F(1) = PAR(2)*(U(2) - U(1))
  F(2) = PAR(1)*U(1) - U(2) - U(1)*U(3)
  F(3) = U(1)*U(2) - PAR(3)*U(3)
  IF (IJAC == 0) RETURN
  DFDU(1,1) = -PAR(2)
  DFDU(1,2) = PAR(2)
  DFDU(1,3) = 0
  DFDU(2,1) = PAR(1) - U(3)
  DFDU(2,2) = -1
  DFDU(2,3) = -U(1)
  DFDU(3,1) = U(2)
  DFDU(3,2) = U(1)
  DFDU(3,3) = -PAR(3)
  IF (IJAC == 1) RETURN
  DFDP(1:3,1:3) = 0
  DFDP(2,1) = U(1)
  DFDP(1,2) = U(2) - U(1)
  DFDP(3,3) = -U(3)
END SUBROUTINE FUNC

SUBROUTINE STPNT(NDIM,U,PAR,T)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM
  DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(IN) :: T
  DOUBLE PRECISION R, S, B

  R = 2.0D0
  S = 10.0D0
  B = 8.0D0/3.0D0
  PAR(1) = R
  PAR(2) = S
  PAR(3) = B
  U(1) = SQRT(B*(R - 1))
  U(2) = SQRT(B*(R - 1))
  U(3) = R - 1
END SUBROUTINE STPNT

SUBROUTINE BCND
END SUBROUTINE BCND

SUBROUTINE ICND
END SUBROUTINE ICND

SUBROUTINE FOPT
END SUBROUTINE FOPT

SUBROUTINE PVLS
END SUBROUTINE PVLS
