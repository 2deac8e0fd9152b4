; desk-tamp: tidying a desk with a UR5e, a soft four-finger gripper and a pen holder.
;
; STRIPS with typing only (no negation, equality or costs) so that pyperplan and
; Fast Downward both accept it. Conditions that would need negation are written
; positively and kept up to date with small counters:
;   (load ?s ?n)   - how many things rest on ?s; ?s is clear when ?n = l0.
;                    The table never moves, so its load is the constant `many`,
;                    whose successor and predecessor is itself.
;   (crowd ?x ?d)  - how many neighbours still interfere with grasping ?x;
;                    a grasp needs d0.
; The ordering rules of the paper emerge from preconditions:
;   * what lies on an object is cleared first: moving ?x needs (load ?x l0);
;   * a ruler on a book leaves before the book moves: same rule, and the book-edge
;     push-grasp needs the ruler to be the last thing on the book;
;   * a ruler on the table waits for what lies in its push path: (push-ready ?r ?o1 ?o2 ?o3)
;     names up to three papers, books or small items that must be moved away first
;     (stacked, or put in the holder); `table`, which never blocks, fills unused slots;
;   * interfering neighbours are pushed apart before any grasp: (crowd ?x d0); each
;     object's pairs are separated in one fixed order, (push-slot ?x ?y ?a ?c) giving the
;     two counters' values at that push, so a push has one ground form per pair (pairs
;     with a book come last, the higher books' first, so loads never deadlock them);
;   * a sheet goes only where it fits: (may-stack ?x ?y) (static) says ?x may rest on ?y
;     (no side more than one ISO paper size larger, books below papers); a paper that
;     fits on nothing is laid aside square with the desk instead.

(define (domain desk)
  (:requirements :strips :typing)
  (:types
    surface item level degree - object
    desktop deformable - surface
    paper book - deformable
    small rigid - item)

  (:constants
    table - desktop
    l0 l1 many - level
    d0 - degree)

  (:predicates
    (on ?x - object ?s - surface)           ; ?x rests directly on ?s
    (load ?s - object ?n - level)           ; number of things resting on ?s
    (next ?n ?m - level)                    ; ?n = ?m + 1 (static)
    (crowd ?x - object ?d - degree)         ; number of interfering neighbours of ?x
    (dnext ?d ?e - degree)                  ; ?d = ?e + 1 (static)
    (interferes ?x ?y - object)             ; ?y still hinders grasping ?x (symmetric)
    (blocks ?y ?x - object)                 ; ?y was found in the way of ?x's primitive: it
                                            ; is pushed away, or leaves, first
    (in-holder ?x - item)                   ; ?x stands in the pen holder
    (push-ready ?r - rigid ?o1 ?o2 ?o3 - object) ; from the table, ?r can be pushed to an
                                            ; edge once ?o1 ?o2 ?o3 are moved away (static)
    (moved-away ?o - object)                ; ?o no longer lies where it blocked a push path
    (stack-top ?s - deformable)             ; the top of the stack being built
    (in-stack ?x - deformable)              ; ?x is part of the stack
    (unstacked ?x - deformable)             ; ?x still has to go onto the stack
    (neat ?x - deformable)                  ; ?x is square with the desk edges, or with the
                                            ; sheet beneath it when stacked
    (settled ?x - deformable)               ; ?x stays where it lies: on the stack, or laid
                                            ; aside on the table
    (may-stack ?x ?y - deformable)          ; ?x fits on ?y and may go there (static)
    ; Static bounds from the snapshot; they prune ground actions that can never apply:
    (may-rest ?x - object ?s - surface)     ; ?x can ever rest on ?s (where it lies, or the
                                            ; table for a paper set aside or a ruler slid off)
    (may-load ?s - surface ?n - level)      ; ?s can ever hold ?n things (n >= 1)
    (push-slot ?x ?y - object ?a ?c - degree)  ; ?x, ?y were within 0.04 m at the snapshot;
                                            ; ?y may be pushed away from ?x when ?x has ?a
                                            ; and ?y has ?c interfering neighbours left
                                            ; (static; one direction where neither can
                                            ; carry a load)
    (from-slot ?x ?y - object ?a - degree)) ; ?y, in the way of ?x, is dealt with when ?x
                                            ; has ?a interfering neighbours left (static)

  ; Contact grasp: fingertips on the support, close while sliding under the object, then
  ; place it upright in the pen holder.
  (:action contact-grasp
    :parameters (?x - small ?s - surface ?n ?m - level)
    :precondition (and (may-rest ?x ?s) (may-load ?s ?n) (next ?n ?m)
                       (on ?x ?s) (crowd ?x d0) (load ?s ?n))
    :effect (and (in-holder ?x) (moved-away ?x) (not (on ?x ?s)) (not (load ?s ?n))
                 (load ?s ?m)))

  ; Push-grasp (Algorithm 1) against a table edge, then into the holder.
  (:action push-grasp-table-edge
    :parameters (?r - rigid ?o1 ?o2 ?o3 - object)
    :precondition (and (on ?r table) (crowd ?r d0) (push-ready ?r ?o1 ?o2 ?o3)
                       (moved-away ?o1) (moved-away ?o2) (moved-away ?o3))
    :effect (and (in-holder ?r) (moved-away ?r) (not (on ?r table))))

  ; Push-grasp against the edge of the book the ruler lies on, then into the holder. What
  ; else lies on the book in the push's way is pushed aside first (crowd).
  (:action push-grasp-book-edge
    :parameters (?r - rigid ?b - book ?n ?m - level)
    :precondition (and (may-rest ?r ?b) (may-load ?b ?n) (next ?n ?m)
                       (on ?r ?b) (crowd ?r d0) (load ?b ?n))
    :effect (and (in-holder ?r) (moved-away ?r) (not (on ?r ?b)) (not (load ?b ?n))
                 (load ?b ?m)))

  ; Separating push that slides a ruler off the paper under it (and off whatever the
  ; paper lies on) onto the table, so the push-grasp cannot co-grasp the paper (the
  ; paper's C311/C411 failure).
  (:action slide-off-paper
    :parameters (?r - rigid ?p - paper ?n ?m - level)
    :precondition (and (may-rest ?r ?p) (may-load ?p ?n) (next ?n ?m)
                       (on ?r ?p) (load ?p ?n))
    :effect (and (on ?r table) (not (on ?r ?p)) (not (load ?p ?n)) (load ?p ?m)))

  ; Separating push: push ?y away from ?x until both are clear of each other.
  (:action push-apart
    :parameters (?x ?y - object ?a ?b ?c ?e - degree)
    :precondition (and (push-slot ?x ?y ?a ?c) (dnext ?a ?b) (dnext ?c ?e)
                       (interferes ?x ?y) (load ?y l0) (crowd ?x ?a) (crowd ?y ?c))
    :effect (and (not (interferes ?x ?y)) (not (interferes ?y ?x))
                 (not (crowd ?x ?a)) (crowd ?x ?b) (not (crowd ?y ?c)) (crowd ?y ?e)))

  ; Separating push of something found in the way of ?x's primitive (by refinement): it is
  ; pushed away from ?x, or, gone already (into the holder, onto the stack), left alone.
  (:action push-apart-from
    :parameters (?x ?y - object ?a ?b - degree)
    :precondition (and (from-slot ?x ?y ?a) (dnext ?a ?b) (blocks ?y ?x) (crowd ?x ?a))
    :effect (and (not (blocks ?y ?x)) (not (crowd ?x ?a)) (crowd ?x ?b)))

  ; Pry-grasp: lever the book up at its spine, pull it onto the top of the stack.
  (:action pry-and-stack
    :parameters (?b - book ?from - surface ?to - book ?n ?m - level)
    :precondition (and (may-rest ?b ?from) (may-load ?from ?n) (next ?n ?m)
                       (may-stack ?b ?to)
                       (on ?b ?from) (unstacked ?b) (load ?b l0) (crowd ?b d0)
                       (stack-top ?to) (load ?to l0) (load ?from ?n))
    :effect (and (not (on ?b ?from)) (on ?b ?to)
                 (not (load ?from ?n)) (load ?from ?m) (not (load ?to l0)) (load ?to l1)
                 (not (stack-top ?to)) (stack-top ?b)
                 (not (unstacked ?b)) (in-stack ?b) (settled ?b) (neat ?b) (moved-away ?b)))

  ; Pry-grasp, then pull the book onto a free spot of the table: frees the sheet under
  ; it, or lays aside a book too large for the stack.
  (:action pry-aside
    :parameters (?b - book ?from - deformable ?n ?m - level)
    :precondition (and (may-rest ?b ?from) (may-load ?from ?n) (next ?n ?m)
                       (on ?b ?from) (unstacked ?b) (load ?b l0) (crowd ?b d0)
                       (load ?from ?n))
    :effect (and (not (on ?b ?from)) (on ?b table) (not (load ?from ?n)) (load ?from ?m)
                 (settled ?b)))

  ; Paper grasp by bending it against the support at a long-edge midpoint, then place it
  ; on the stack aligned with the sheet below.
  (:action place-paper
    :parameters (?p - paper ?from - surface ?to - deformable ?n ?m - level)
    :precondition (and (may-rest ?p ?from) (may-load ?from ?n) (next ?n ?m)
                       (may-stack ?p ?to)
                       (on ?p ?from) (unstacked ?p) (load ?p l0) (crowd ?p d0)
                       (stack-top ?to) (load ?to l0) (load ?from ?n))
    :effect (and (not (on ?p ?from)) (on ?p ?to)
                 (not (load ?from ?n)) (load ?from ?m) (not (load ?to l0)) (load ?to l1)
                 (not (stack-top ?to)) (stack-top ?p)
                 (not (unstacked ?p)) (in-stack ?p) (settled ?p) (neat ?p) (moved-away ?p)))

  ; Paper grasp, then lay the sheet back on the table, square with the desk: clears a
  ; book the stack needs, or puts aside a sheet too large for the stack.
  (:action set-paper-aside
    :parameters (?p - paper ?from - deformable ?n ?m - level)
    :precondition (and (may-rest ?p ?from) (may-load ?from ?n) (next ?n ?m)
                       (on ?p ?from) (unstacked ?p) (load ?p l0) (crowd ?p d0)
                       (load ?from ?n))
    :effect (and (not (on ?p ?from)) (on ?p table) (not (load ?from ?n)) (load ?from ?m)
                 (settled ?p) (neat ?p)))

  ; Reorientation: push a corner along an arc until the edges are square. Only a sheet
  ; that stays where it is (the lone sheet, one on the stack, or one laid aside) is
  ; reoriented.
  (:action reorient
    :parameters (?x - deformable)
    :precondition (and (settled ?x) (load ?x l0) (crowd ?x d0))
    :effect (neat ?x))

  ; The same push on a stacked sheet that carries only the next sheet of the stack: the
  ; sheets above turn with it (each stays square with the one below, or is squared after).
  (:action reorient-stack
    :parameters (?x ?y - deformable)
    :precondition (and (in-stack ?x) (in-stack ?y) (on ?y ?x) (load ?x l1) (crowd ?x d0))
    :effect (neat ?x)))
