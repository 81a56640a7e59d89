!----------------------------------------------------------------------
! ab: the A -> B reaction in a stirred tank, as a Fortran user file
! (the same model as ab.c):
!   U1' = -U1 + P1 (1 - U1) exp(U2)
!   U2' = -U2 + P1 P2 (1 - U1) exp(U2) - P3 U2
! with P2 = 14, P3 = 2, starting from the trivial state at P1 = 0.
!----------------------------------------------------------------------

SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
  DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM,NDIM), DFDP(NDIM,*)
  DOUBLE PRECISION U1, U2, P1, P2, P3, E

  U1 = U(1)
  U2 = U(2)
  P1 = PAR(1)
  P2 = PAR(2)
  P3 = PAR(3)
  E = EXP(U2)
  F(1) = -U1 + P1*(1 - U1)*E
  F(2) = -U2 + P1*P2*(1 - U1)*E - P3*U2
  IF (IJAC == 0) RETURN
  DFDU(1,1) = -1 - P1*E
  DFDU(1,2) = P1*(1 - U1)*E
  DFDU(2,1) = -P1*P2*E
  DFDU(2,2) = -1 + P1*P2*(1 - U1)*E - P3
  IF (IJAC == 1) RETURN
  DFDP(1,1) = (1 - U1)*E
  DFDP(2,1) = P2*(1 - U1)*E
  DFDP(1,2) = 0
  DFDP(2,2) = P1*(1 - U1)*E
  DFDP(1,3) = 0
  DFDP(2,3) = -U2
END SUBROUTINE FUNC

SUBROUTINE STPNT(NDIM,U,PAR,T)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM
  DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(IN) :: T

  PAR(1) = 0.0D0
  PAR(2) = 14.0D0
  PAR(3) = 2.0D0
  U(1) = 0.0D0
  U(2) = 0.0D0
END SUBROUTINE STPNT

SUBROUTINE BCND
END SUBROUTINE BCND

SUBROUTINE ICND
END SUBROUTINE ICND

SUBROUTINE FOPT
END SUBROUTINE FOPT

SUBROUTINE PVLS
END SUBROUTINE PVLS
